"""``piezocantilever noise``: noise budget, integrated noise and the minimum
detectable force over a band.

The noise flags are the keys of the config's ``[noise]`` table spelled with
dashes (``carrier_count`` is ``--carrier-count``); a flag wins over the
table. ``--out`` writes the budget's table
(:meth:`~piezocantilever.readout.noise.NoiseBudget.columns`), whose total
``psd_v2_per_hz`` is what ``calibrate --thermal`` reads.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from .common import (add_output_arguments, command, commit, declare_outputs, finish,
                     load_description, note, quantity)


def add_band_argument(p) -> None:
    p.add_argument("--band", required=True, metavar="F_LO:F_HI", type=parse_band,
                   help="frequency band [Hz], e.g. 1:10e3 or '1 Hz:10 kHz'")


def parse_band(text: str) -> tuple[float, float]:
    """``"1:10e3"`` or ``"1 Hz:10 kHz"`` -> (1.0, 10000.0) [Hz] (an argparse type)."""
    import argparse
    lo, sep, hi = (text or "").partition(":")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text[:40]!r} must read F_LO:F_HI in Hz, "
                                         "e.g. 1:10e3")
    a = quantity("Hz", what="--band low edge")(lo.strip())
    b = quantity("Hz", what="--band high edge")(hi.strip())
    if not a < b:
        raise argparse.ArgumentTypeError(f"{text[:40]!r} must satisfy 0 < F_LO < F_HI")
    return a, b


def add_noise_arguments(p) -> None:
    """One flag per ``[noise]`` key (module docstring)."""
    from ..config import NOISE_KEYS
    from ..config.schema import UNSET, schema_key
    p.set_defaults(noise_flags=True)
    g = p.add_argument_group("noise model (SI numbers or quoted with units; each also read "
                             "from the config's [noise] table, the flag winning)")
    for key in NOISE_KEYS:
        # help and default the schema's; the value checked as the table's (config.describe)
        k = schema_key("noise", key)
        g.add_argument("--" + key.replace("_", "-"), dest=key, default=None,
                       metavar="N" if k.unit == "int" else "VALUE", help=k.help + (
                           "" if k.unit in ("int", "number") else f" [{k.unit}]") + (
                           "" if k.value is UNSET else f" (default {k.value:g})"))


def band_readout(args):
    """The run's :class:`~piezocantilever.readout.noise.NoiseReadout` (the noise
    flags winning over ``[noise]``), a ``--band`` reaching past the highest mode
    its noise model holds refused."""
    from ..beam import mode_set
    rc = load_description(args).readout
    n_modes, band = rc.noise.n_modes, args.band
    top = float(mode_set(rc.sensor, n_modes).frequencies_hz[-1])
    if band[1] > top:
        raise ParameterError(f"--band upper edge {band[1]:g} Hz lies above mode {n_modes} "
                             f"({top:.4g} Hz), the highest the noise model holds; lower it, "
                             "or raise --modes")
    return rc


def register(sub) -> None:
    p = command(sub, "noise", run, help="noise budget and minimum detectable force over a band")
    add_band_argument(p)
    add_noise_arguments(p)
    add_output_arguments(p, out="write a CSV of the PSD: frequency_hz, psd_v2_per_hz (total), "
                                "psd_<source>_v2_per_hz, force_density_n_per_rthz",
                         plot="draw the PSD of every source")


def run(args) -> int:
    from ..readout.noise import bias_tradeoff, band_grid, noise_budget, resolution
    outs, out, plot = declare_outputs(args)
    band, rc = args.band, band_readout(args)
    nm, sensor = rc.noise, rc.sensor
    r = resolution(sensor, nm, band=band)
    from ..readout.thermal import self_heating
    body = {**r.to_dict(), **self_heating(sensor).to_dict(),  # theory 16.6
            "resistance_ohm": sensor.piezoresistor.resistance, "carrier_count": nm.carrier_count}
    notes = list(r.notes)
    if nm.hooge_alpha == 0:
        notes.append("no Hooge 1/f noise: --hooge-alpha is 0")
    if nm.amplifier.voltage_density == 0 and nm.amplifier.current_density == 0:
        notes.append("noiseless amplifier: give --amplifier-voltage-noise / "
                     "--amplifier-current-noise")
    vb = sensor.bridge.bias
    tr = bias_tradeoff(sensor, nm, band=band, biases=[vb / 2, vb, 2 * vb])
    body.update(notes=notes, bias_tradeoff=tr.to_dict())
    if out is not None or plot is not None:
        b = noise_budget(sensor, nm, np.unique(np.concatenate([
            np.geomspace(band[0], band[1], 600),
            band_grid(sensor, band, n_modes=nm.n_modes, points=200)])))
        commit(outs, out=out, columns=lambda: (b.columns(), None), plot=plot, figure=b.plot)
    note(*notes, prefix="note: ")
    return finish(args, body, sensor=sensor, out=out, plot=plot,
                  text=lambda: _print(band, nm, sensor, r, tr))


def _print(band, nm, sensor, r, tr) -> None:
    lo, hi = band
    print(f"band {lo:g} Hz .. {hi:g} Hz, T = {nm.temperature:g} K, "
          f"R = {sensor.piezoresistor.resistance:.6g} ohm")
    print(f"{'source':<18} {'rms over band':>16}")
    for k, val in r.rms.items():
        print(f"{k:<18} {val * 1e9:>13.4g} nV")
    print(f"{'total':<18} {r.total_rms * 1e9:>13.4g} nV")
    print(f"sensitivity (DPM, static)  {r.sensitivity:.6g} V/N   "
          f"(LPM {r.lumped_sensitivity:.6g} V/N)")
    print(f"minimum detectable force   static {r.mdf_static * 1e9:.4g} nN, "
          f"dynamic (DPM) {r.mdf_dynamic * 1e9:.4g} nN, lumped {r.mdf_lumped * 1e9:.4g} nN")
    print(f"self-heating               {r.power['per_arm_w'] * 1e3:.4g} mW per arm "
          f"(V_b^2 / 4R), {r.power['bridge_w'] * 1e3:.4g} mW in the bridge")
    print("bias trade-off (half, this, double bias): " + "; ".join(
        f"{b:.3g} V -> {p * 1e3:.3g} mW/arm, {m * 1e9:.4g} nN" for b, p, m in zip(
            tr.bias, tr.power_per_arm, tr.mdf_dynamic)))
