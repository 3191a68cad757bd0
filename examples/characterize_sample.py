"""Characterizing a sample from Python: probe a simulated Kelvin-Voigt sample
under force control, identify its law from the record an experiment would
have, and identify a curve given as arrays.

1. ``characterize``: a sine force protocol on a 5 N/m, 0.2 mN s/m sample;
2. ``identify_record``: the same identification from arrays you hold
   (time, bridge voltage, stage advance), e.g. read from your own files.

Run: python examples/characterize_sample.py
"""

from piezocantilever import presets
from piezocantilever.characterization import FitOptions, characterize, identify_record
from piezocantilever.control import KelvinVoigt


def main() -> dict:
    sensor = presets.prc400()
    truth = KelvinVoigt(stiffness=5.0, damping=2e-4)
    r = characterize(sensor, sample=truth, protocol="sine:150 nN:1 kHz:250 nN",
                     duration=0.03, seed=0)
    ident = r.identification
    for name, value in ident.values.items():
        print(f"{name:<10} {value:.4g} +- {ident.uncertainties[name]:.2g} "
              f"{ident.units[name]}")
    fig = ident.plot()

    # the same record as arrays: what identify_record takes from your own data
    loop = r.loop
    again = identify_record(sensor, FitOptions(model="kelvin-voigt", baseline="offset",
                                               contact_weight=0.0),
                            t=loop.t, voltage=loop["voltage_measured"],
                            advance=loop["base_measured"], force_estimate="dynamic",
                            base_sign=1)
    print(f"from arrays: stiffness {again.values['stiffness']:.4g} N/m ({again.status})")
    return {"identification": ident, "from_arrays": again, "truth": truth, "figure": fig}


if __name__ == "__main__":
    main()
