"""The noise budget of your own cantilever from Python: the sensor and its
readout from one config, the PSD of every source, the minimum detectable
force over a band, and a noisy record.

1. describe the sensor once (the same resolution every command reads): the
   resistance follows the resistor's geometry;
2. the noise budget and the resolution over 1 Hz .. 10 kHz;
3. a record of the readout noise, whose rms is the budget's integral.

Run: python examples/noise_budget.py
"""

import math
import tempfile
from pathlib import Path

import numpy as np

from piezocantilever.config import load_description
from piezocantilever.readout.noise import noise_budget, resolution
from piezocantilever.readout.records import noise_record

CONFIG = """
preset = "prc400"
[noise]
sheet_resistance = "100 ohm"
resistor_width = "5 um"
junction_depth = "0.3 um"
doping = "1e19 cm^-3"
hooge_alpha = 1e-5
amplifier_voltage_noise = "4 nV/Hz^0.5"
"""


def main() -> dict:
    path = Path(tempfile.mkdtemp()) / "own.toml"
    path.write_text(CONFIG)
    d = load_description(path)  # geometry, resistance, noise and medium, resolved once
    sensor, noise = d.sensor, d.noise
    print(f"R = {sensor.piezoresistor.resistance:.4g} ohm (from the geometry), "
          f"N = {noise.carrier_count:.3g} carriers, medium {d.medium['name']}")
    print(d.defaults_line())

    # 2. the budget over a band and the force it resolves
    r = resolution(sensor, noise, band=(1.0, 10e3))
    for source, rms in r.rms.items():
        print(f"  {source:<18} {rms * 1e9:8.4g} nV rms")
    print(f"minimum detectable force {r.mdf_dynamic * 1e9:.4g} nN (dynamic), "
          f"{r.mdf_static * 1e9:.4g} nN (static)")
    budget = noise_budget(sensor, noise, np.geomspace(1.0, 1e6, 400))
    fig = budget.plot()

    # 3. a noise record at 2 MHz: its variance is the integral of the PSD to 1 MHz
    dt, n = 0.5e-6, 1 << 16
    v = noise_record(sensor, noise, n=n, dt=dt, rng=np.random.default_rng(0))
    f = np.fft.rfftfreq(n, dt)[1:]
    expected = math.sqrt(np.trapezoid(noise_budget(sensor, noise, f).total, f))
    print(f"record rms {np.std(v) * 1e6:.4g} uV, budget {expected * 1e6:.4g} uV")
    return {"resistance": sensor.piezoresistor.resistance, "resolution": r,
            "record_rms": float(np.std(v)), "expected_rms": expected, "figure": fig}


if __name__ == "__main__":
    main()
