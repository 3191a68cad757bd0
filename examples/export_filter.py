"""Exporting the force estimator from Python: design the Kalman filter a
controller runs at 1 MHz, export it as C, JSON and MAT, and check that the
exported filter reproduces the Python one.

1. ``design_estimator``: the sampled filter, its noise assumption taken from
   the sensor's noise model (as ``export`` and ``estimate-force`` do);
2. ``export``: the files, with the test vectors they are checked against;
3. ``verify`` needs a C compiler; the JSON's matrices are read back here.

Run: python examples/export_filter.py
"""

import json
import tempfile
from pathlib import Path

from piezocantilever.config import load_description
from piezocantilever.export import design_estimator, export
from piezocantilever.readout.records import white_voltage_density


def main() -> dict:
    d = load_description(preset="prc400")
    en = white_voltage_density(d.sensor, d.noise)
    design = design_estimator(d.sensor, estimator="kalman", n_modes=4, rate_hz=1e6,
                              voltage_noise_density=en)
    out = Path(tempfile.mkdtemp()) / "port"
    res = export(design, out=out, targets=("c", "json", "mat"), name="pc_force",
                 source="preset prc400")
    print(f"{design.n_states} states, {design.form} realisation; wrote "
          f"{', '.join(res.files)}")
    doc = json.loads((out / "pc_force.json").read_text())
    print(f"the exported filter's inputs: {[i['name'] for i in doc['inputs']]}, "
          f"outputs: {[o['name'] for o in doc['outputs']]}")
    return {"design": design, "files": res.files, "document": doc, "noise_density": en}


if __name__ == "__main__":
    main()
