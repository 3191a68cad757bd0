"""From a recorded voltage to the tip force, then force control and sample
identification, with the PRC-400-like preset (representative values).

1. simulate a 100 nN force step on a cantilever whose base vibrates, as a
   recording sampled at 1 MHz with the bridge's Johnson noise;
2. recover the force from that recording with the Kalman estimator (DPM-4)
   and with the lumped-model baseline;
3. press on a 5 N/m Kelvin-Voigt sample under MRC-PE force control and
   identify its stiffness and damping from the voltage and stage position.

Run: python examples/estimate_and_control.py
"""

import numpy as np

from piezocantilever import presets
from piezocantilever.control import KelvinVoigt, Spring, simulate_loop
from piezocantilever.estimation import estimate_force
from piezocantilever.models import dpm
from piezocantilever.readout.noise import bridge_johnson_density
from piezocantilever.characterization import characterize


def main() -> dict:
    s = presets.prc400()
    rng = np.random.default_rng(1)

    # 1. a recording: truth DPM-12, base shaken at 3 kHz by 2 nm
    dt = 1e-6
    t = np.arange(3000) * dt
    force = np.where(t >= 0.5e-3, 100e-9, 0.0)
    w = 2 * np.pi * 3e3
    base = 2e-9 * np.sin(w * t)
    v = dpm(s, 12, form="static-correction").simulate(
        t, force=force, base_acceleration=-w * w * base)["voltage"]
    v = v + bridge_johnson_density(s) / np.sqrt(2 * dt) * rng.standard_normal(t.size)

    # 2. force from voltage and base position
    late = t > 1.5e-3
    out = {}
    for method in ("kalman", "lpm"):
        f = estimate_force(method, s, t=t, voltage=v, base=base, base_input="position").force
        out[method] = float(np.mean(f[late]))
        print(f"{method:>7}: mean force after the step {out[method] * 1e9:7.2f} nN "
              f"(true 100 nN)")

    # 3. force control on a spring, then identification of a Kelvin-Voigt sample
    loop = simulate_loop(s, sample=Spring(5.0), trajectory="ramp:10e-9:300e-9:0.03",
                         duration=0.05, controller="mrcpe", estimator="kalman")
    m = loop.metrics(start=0.005)
    print(f"MRC-PE ramp tracking: {m['rms_error_relative'] * 100:.2f} % RMS of the true force")
    ch = characterize(s, sample=KelvinVoigt(5.0, 2e-4), protocol="sine:150e-9:1000:250e-9",
                      duration=0.05)
    ident = ch.identification
    print(f"identified: k = {ident.values['stiffness']:.4g} N/m (true 5), "
          f"c = {ident.values['damping']:.4g} N s/m (true 2e-4)")
    out.update(tracking=m["rms_error_relative"], stiffness=ident.values["stiffness"],
               damping=ident.values["damping"])
    return out


if __name__ == "__main__":
    main()
