"""Quick start: sensitivity, modes, zeros and a step response of the
PRC-400-like preset, from Python.

Run: python examples/quickstart.py
"""

import numpy as np

from piezocantilever import presets
from piezocantilever.models import dpm, exact_frequency_response, lpm


def main() -> dict:
    s = presets.prc400()
    exact = exact_frequency_response(s, [0.0])[0].real
    print(f"stiffness {s.stiffness:.4g} N/m, exact sensitivity {exact:.5g} V/N")
    print(f"LPM sensitivity {lpm(s).sensitivity():.5g} V/N "
          f"({lpm(s).sensitivity() / exact - 1:+.1%})")
    for n in (1, 2, 3, 4):
        print(f"DPM-{n} (classical) {dpm(s, n, form='classical').sensitivity() / exact - 1:+.3%}")

    m = dpm(s, 8, form="static-correction", points=[s.cantilever.length / 2])
    w1 = m.modes.omega[0]
    rhp = [z / w1 for z in m.zeros() if z.real > 0][:2]
    print("first right-half-plane zeros of force -> voltage [omega_1]:",
          ", ".join(f"{z.real:.3f}" for z in rhp))

    t = np.arange(40000) * 5e-7  # 20 ms at 2 MHz: Q = 160 rings for ~2 ms
    res = m.simulate(t, force=np.where(t > 1e-4, 100e-9, 0.0))
    print(f"100 nN step: final V_o {res['voltage'][-1] * 1e3:.4f} mV "
          f"(static {100e-9 * m.sensitivity() * 1e3:.4f} mV), tip "
          f"{res['tip_deflection'][-1] * 1e9:.2f} nm")
    return {"exact": exact, "final_voltage": res["voltage"][-1], "gain": m.sensitivity()}


if __name__ == "__main__":
    main()
