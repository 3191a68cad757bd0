"""Validate ``characterize`` on real force curves against nanite's Hertz fit.

Every curve that afmformats reads with a spring constant and uniform
sampling is

1. fitted by nanite as a user runs it: its default preprocessing (the list
   of its command-line profile, ``compute_tip_position``,
   ``correct_force_offset``, ``correct_tip_offset``) and its default fit
   (``Indentation.fit_model``: model ``hertz_para``, the whole approach
   segment, contact point and force offset fitted, residuals near the contact
   point weighted over ``weight_cp`` = 1 um), with the tip radius R and
   Poisson's ratio nu given; once more without the weighting
   (``weight_cp=0``), and once with PyJibe's recommended preprocessing (the
   list above and ``correct_split_approach_retract``). A record whose file
   labels no retract (Igor files) is split by that step for all of them, as
   PyJibe does, since nanite would otherwise fit approach and retract as one.
   A fourth fit, nanite's default on the force with the noise our record
   adds (below), tells what the noise alone does to nanite's answer;
2. turned into a record of our voltage route: the sensor is the PRC-400
   preset with its thickness chosen so that its stiffness equals the curve's
   spring constant; voltage = force x the sensor's static V/N + a bridge
   offset + a drift linear in time + white noise at the sensor's own level
   (Johnson noise of the bridge over the record's band, from its noise
   model); base_position = -(measured height), our advance toward the sample
   (``--flip-base`` passes the opposite sign, which must be detected);
   time uniform at the record's rate; approach and retract passed whole,
   with no segment column;
3. identified by :func:`piezocantilever.characterization.identify_record`
   (model hertz, the same R and nu, every other choice by default).

The same curve with the voltage's sign flipped must be refused. A curve
whose deepest approach samples rise less than five standard errors above
nanite's fitted offset (the mean of the last 1, 3, 10 or 30 samples) never
reached contact: it counts as right when we refuse it. Records sampled at
different rates in different segments, and records whose measured height
stays put over the approach, cannot be passed as a uniform voltage record
and are skipped, with the reason.

Curves are told apart by a hash of their force (the same curve stands in
several files of the two source distributions). The curves of the files in
``DEVELOPMENT`` were looked at while the method was written; the others are
held out, and the summary gives both groups.

    python benchmarks/validate_characterization.py --data DIR [--out FILE]

DIR is searched recursively for AFM files (e.g. the ``tests/data``,
``docs/data`` and ``examples/data`` folders of the afmformats and nanite
source distributions); zip archives are opened and their text files read.
"""

from __future__ import annotations

import argparse
import copy
import hashlib
import json
import math
import sys
import tempfile
import warnings
import zipfile
from pathlib import Path

import numpy as np

AFM_SUFFIXES = (".jpk-force", ".jpk-force-map", ".jpk-qi-data", ".jpk-qi-series", ".ibw",
                ".h5", ".tab", ".txt", ".zip")
TIP_RADIUS = 10e-6
POISSON = 0.5
MIN_APPROACH = 50
WITHIN = 0.15
OFFSET_V = 2e-3  # bridge offset [V]
DRIFT_FRACTION = 0.2  # drift over the record, in units of the force's span
NANITE_PREPROCESSING = ["compute_tip_position", "correct_force_offset", "correct_tip_offset"]
PYJIBE_PREPROCESSING = NANITE_PREPROCESSING + ["correct_split_approach_retract"]
# the files whose curves were looked at while the method was written
DEVELOPMENT = {
    "force-map2x2-example.jpk-force-map", "force-save-example.jpk-force",
    "fmt-jpk-fd_2020.02.07-16.29.05.036.jpk-qi-data",
    "fmt-jpk-fd_flipsign_2015.05.22-15.31.49.352.jpk-force",
    "fmt-jpk-fd_map-data-reference-points.jpk-force-map",
    "fmt-jpk-fd_map0d_extracted.jpk-force-map", "fmt-jpk-fd_map2x2_extracted.jpk-force-map",
    "fmt-jpk-fd_qi-data-2021.04.13.jpk-qi-series", "fmt-jpk-fd_spot3-0192.jpk-force",
    "zebrafish-head-section-gray-matter.jpk-force", "fmt-jpk-fd_map1d_2016-11-07.jpk-force-map",
    "fmt-jpk-fd_map_bad_2013-05-27_1.jpk-force-map",
    "fmt-jpk-fd_map_bad_2013-05-27_2.jpk-force-map",
    "fmt-jpk-fd_single_bad_2017-01-16_1.jpk-force",
    "fmt-jpk-fd_single_tilted-baseline-drift-mitotic_2021-01-29.jpk-force",
    "fmt-jpk-fd_single_tilted-baseline-shift-adyp_2023-06-26.jpk-force",
}


def sensor_for(k: float):
    """The PRC-400 preset with the thickness that gives stiffness k [N/m]."""
    from piezocantilever import presets
    base = presets.prc400()
    t = base.cantilever.thickness * (k / base.stiffness) ** (1.0 / 3.0)
    return base.with_cantilever(thickness=t)


def static_sensitivity(sensor) -> float:
    """The sensor's static V/N (:func:`piezocantilever.readout.static_sensitivity`)."""
    from piezocantilever.readout import static_sensitivity as s
    return float(s(sensor))


def _candidates(root: Path, tmp: Path):
    """(display name, path) of every file to try, zip members extracted to ``tmp``."""
    for p in sorted(root.rglob("*")):
        if not p.is_file() or p.suffix.lower() not in AFM_SUFFIXES:
            continue
        if p.suffix.lower() == ".zip":
            try:
                with zipfile.ZipFile(p) as z:
                    for m in z.namelist():
                        if m.lower().endswith(".txt"):
                            out = tmp / p.stem / Path(m).name
                            out.parent.mkdir(parents=True, exist_ok=True)
                            out.write_bytes(z.read(m))
                            yield f"{p.name}/{Path(m).name}", out
            except zipfile.BadZipFile:
                continue
            continue
        yield p.name, p


def _uniform(t: np.ndarray, segment: np.ndarray) -> bool:
    """One sampling rate throughout: the median step of every segment within 1 %
    of the others' (a single odd step where a segment starts is allowed)."""
    steps = [float(np.median(np.diff(t[segment == s]))) for s in np.unique(segment)
             if np.sum(segment == s) > 2]
    return bool(steps) and max(steps) <= 1.01 * min(steps)


def _moves(height: np.ndarray, segment: np.ndarray) -> bool:
    """The measured height changes over most of the approach (a record whose
    position channel stays put while the force changes does not say where the
    stage was)."""
    h = height[segment == segment[0]]
    d = np.abs(np.diff(h))
    return bool(d.size) and float(np.mean(d > 0)) > 0.5


def load_curves(root: Path, *, skipped: list | None = None):
    """(name, file name, nanite Indentation) of every usable curve under ``root``,
    each curve once. ``skipped`` collects (name, reason) of the others."""
    import nanite
    skipped = [] if skipped is None else skipped
    seen = {}
    out = []
    tmp = Path(tempfile.mkdtemp(prefix="validate-characterization-"))
    for shown, p in _candidates(Path(root), tmp):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                group = nanite.load_group(p)
        except BaseException as exc:  # the readers raise their own classes
            if isinstance(exc, KeyboardInterrupt):
                raise
            skipped.append((shown, f"not read: {type(exc).__name__}"))
            continue
        for i, d in enumerate(group):
            name = shown if len(group) == 1 else f"{shown}:{i}"
            md = d.metadata
            if not math.isfinite(float(md.get("spring constant", math.nan))):
                skipped.append((name, "no spring constant"))
                continue
            seg = np.asarray(d["segment"])
            if "time" in d.columns and not _uniform(np.asarray(d["time"], float), seg):
                skipped.append((name, "segments sampled at different rates"))
                continue
            if not _moves(np.asarray(d["height (measured)"], float), seg):
                skipped.append((name, "the measured height stays put over the approach"))
                continue
            h = hashlib.sha1(np.asarray(d["force"], float).tobytes()).hexdigest()
            if h in seen:
                skipped.append((name, f"the same curve as {seen[h]}"))
                continue
            if int(np.sum(np.asarray(d["segment"]) == 0)) < MIN_APPROACH:
                skipped.append((name, f"fewer than {MIN_APPROACH} approach points"))
                continue
            seen[h] = name
            out.append((name, Path(shown.split("/")[0]).name, d))
    return out


def _one_segment(data) -> bool:
    return int(np.unique(np.asarray(data["segment"])).size) == 1


def _rise(f: np.ndarray, noise: float) -> float:
    """The largest over k = 1, 3, 10, 30 of the mean of the last k samples of
    ``f`` (less its offset) in standard errors noise / sqrt(k)."""
    return max(float(np.mean(f[-k:])) / (noise / math.sqrt(k)) for k in (1, 3, 10, 30)
               if k <= f.size) if noise > 0 else math.inf


def nanite_fit(data, *, weight_cp="default", preprocessing=None) -> dict:
    """nanite's Hertz fit of the approach: {"E": Pa or nan, "rise": standard errors}.

    ``rise`` is that of the deepest samples of the approach above nanite's
    fitted offset (:func:`_rise`): below five, the curve never reached contact.
    """
    idnt = copy.deepcopy(data)  # the preprocessing changes the force in place
    pre = list(preprocessing or NANITE_PREPROCESSING)
    if _one_segment(data) and "correct_split_approach_retract" not in pre:
        pre.append("correct_split_approach_retract")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idnt.apply_preprocessing(pre)
        params = idnt.get_initial_fit_parameters(model_key="hertz_para")
        for p in params.values():  # single-precision records give float32 guesses,
            p.set(value=float(p.value))  # which nanite cannot hash
        params["R"].set(value=TIP_RADIUS)
        params["nu"].set(value=POISSON)
        kw = {} if weight_cp == "default" else {"weight_cp": weight_cp}
        idnt.fit_model(model_key="hertz_para", params_initial=params, segment=0, **kw)
    fp = idnt.fit_properties
    if not fp.get("success", False):
        return {"E": math.nan, "rise": math.nan}
    pf = fp["params_fitted"]
    seg = np.asarray(idnt["segment"]) == 0
    f = np.asarray(idnt["force"], float)[seg] - float(pf["baseline"].value)
    noise = float(1.4826 * np.median(np.abs(np.diff(f) - np.median(np.diff(f))))
                  / math.sqrt(2))
    return {"E": float(pf["E"].value), "rise": _rise(f, noise)}


def _noise_rms(sensor, rate: float, duration: float) -> float:
    """The sensor's own output noise [V rms] over the record's band (1 / T to fs / 2)."""
    from piezocantilever.readout.noise import NoiseModel, resolution
    lo = max(1.0 / duration, 0.01)
    return float(resolution(sensor, NoiseModel(), band=(lo, 0.5 * rate)).total_rms)


def voltage_record(data, *, offset_v: float = OFFSET_V, drift_fraction: float = DRIFT_FRACTION,
                   noise: bool = True, seed: int = 0, base_sign: int = 1,
                   voltage_sign: int = 1):
    """(sensor, t, voltage, base_position, rate) of our voltage route (module docstring)."""
    k = float(data.metadata["spring constant"])
    sensor = sensor_for(k)
    S = static_sensitivity(sensor)
    force = np.asarray(data["force"], float)
    height = np.asarray(data["height (measured)"], float)
    if "time" in data.columns:
        dt = float(np.median(np.diff(np.asarray(data["time"], float))))
    else:
        dt = 1.0 / float(data.metadata.get("rate approach", 1000.0))
    t = np.arange(force.size) * dt
    span = float(np.ptp(force))
    drift = drift_fraction * span * S / max(t[-1], dt)  # V/s
    voltage = force * S + offset_v + drift * t
    if noise:
        rms = _noise_rms(sensor, 1.0 / dt, max(t[-1], dt))
        voltage = voltage + np.random.default_rng(seed).normal(0.0, rms, force.size)
    return sensor, t, voltage_sign * voltage, -base_sign * height, 1.0 / dt


def with_noise(data, *, seed: int = 0):
    """The curve with the force noise our voltage record adds (no offset, no drift),
    as an Indentation nanite can fit: the reference that sees the same noise."""
    import nanite
    sensor, t, v, _, _ = voltage_record(data, offset_v=0.0, drift_fraction=0.0, seed=seed)
    cols = {c: np.asarray(data[c]) for c in data.columns
            if c in ("force", "height (measured)", "height (piezo)", "segment", "time")}
    cols["force"] = v / static_sensitivity(sensor)
    return nanite.Indentation(data=cols, metadata=data.metadata)


def ours(data, **record) -> dict:
    from piezocantilever.characterization import FitOptions, identify_record
    sensor, t, v, a, rate = voltage_record(data, **record)
    opts = FitOptions(model="hertz", tip_radius=TIP_RADIUS, poisson=POISSON)
    r = identify_record(sensor, opts, t=t, voltage=v, advance=a, source="curve")
    return {"status": r.status, "E": r.values.get("youngs_modulus"),
            "E_sd": r.uncertainties.get("youngs_modulus"), "flags": r.quality.get("flags"),
            "force_estimate": r.info.get("force_estimate"), "rate_hz": rate,
            "n_points": r.n_points, "k_n_per_m": float(data.metadata["spring constant"])}


def _statistics(rows, key: str) -> dict:
    """Agreement with the reference ``key`` over the curves that reached contact."""
    contact = [r for r in rows if r.get("reference_contact")]
    ratios = [r["E"] / r[key] for r in contact if r.get("E") and r.get(key)
              and math.isfinite(r[key]) and r[key] > 0]
    dev = np.array([abs(x - 1.0) for x in ratios])
    n = len(contact)
    no_contact = [r for r in rows if not r.get("reference_contact")]
    return {"n_compared": n, "n_ours_ok": int(dev.size),
            "fraction_within_15pct": float(np.sum(dev < WITHIN)) / n if n else None,
            "median_abs_disagreement": float(np.median(np.concatenate(
                [dev, np.full(n - dev.size, np.inf)]))) if n else None,
            "n_no_contact": len(no_contact),
            "n_no_contact_refused": sum(1 for r in no_contact if not r.get("E"))}


def validate(root: Path, *, seed: int = 0, noise: bool = True, verbose: bool = True) -> dict:
    skipped: list = []
    curves = load_curves(root, skipped=skipped)
    rows = []
    for name, fname, d in curves:
        row = {"curve": name, "held_out": fname not in DEVELOPMENT,
               "one_segment_file": _one_segment(d)}
        for key, kw in (("E_nanite", {}), ("E_nanite_unweighted", {"weight_cp": 0}),
                        ("E_pyjibe", {"preprocessing": PYJIBE_PREPROCESSING}),
                        ("E_nanite_same_noise", {})):
            try:
                fit = nanite_fit(with_noise(d, seed=seed) if key == "E_nanite_same_noise"
                                 else d, **kw)
            except Exception as exc:  # nanite's own failures
                fit = {"E": math.nan, "rise": math.nan}
                row[f"{key}_error"] = f"{type(exc).__name__}: {exc}"
            row[key] = fit["E"]
            if key == "E_nanite":
                row["reference_contact"] = bool(fit["rise"] >= 5.0)
        for tag, kw in (("", {}), ("_flipped_base", {"base_sign": -1}),
                        ("_flipped_voltage", {"voltage_sign": -1})):
            try:
                res = ours(d, seed=seed, noise=noise, **kw)
            except ValueError as exc:
                res = {"status": f"refused: {exc}", "E": None}
            if not tag:
                row.update(res)
            else:
                row[f"status{tag}"] = res["status"]
                row[f"E{tag}"] = res.get("E")
        rows.append(row)
        if verbose:
            ref = row.get("E_nanite") or math.nan
            ratio = row["E"] / ref if row.get("E") and ref > 0 else math.nan
            print(f"{name[:52]:52s} {'held out' if row['held_out'] else 'dev     '} "
                  f"{row.get('rate_hz', 0):7.0f} Hz  nanite {ref:10.4g} Pa  ours "
                  f"{row.get('E') or math.nan:10.4g} Pa  ratio {ratio:7.4f}  "
                  f"{row['status'][:44]} {','.join(row.get('flags') or [])}")
    summary = {}
    for group, sel in (("all", rows), ("development", [r for r in rows if not r["held_out"]]),
                       ("held_out", [r for r in rows if r["held_out"]])):
        summary[group] = {key: _statistics(sel, key) for key in
                          ("E_nanite", "E_nanite_unweighted", "E_pyjibe",
                           "E_nanite_same_noise")}
    same = [r for r in rows if r.get("E")]
    summary["flipped_base_same_E"] = sum(
        1 for r in same if r.get("E_flipped_base") and
        abs(r["E_flipped_base"] / r["E"] - 1) < 1e-6)
    summary["flipped_base_of"] = len(same)
    summary["flipped_voltage_refused"] = sum(1 for r in rows if not r.get("E_flipped_voltage"))
    summary["flipped_voltage_of"] = len(rows)
    return {"summary": summary, "curves": rows, "skipped": skipped,
            "tip_radius_m": TIP_RADIUS, "poisson": POISSON, "drift_fraction": DRIFT_FRACTION,
            "offset_v": OFFSET_V}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="folder searched for AFM curves")
    ap.add_argument("--out", default="validate_characterization.json")
    ap.add_argument("--seed", type=int, default=0, help="seed of the added noise")
    ap.add_argument("--no-noise", action="store_true",
                    help="offset and drift only: the comparison of the data handling alone")
    args = ap.parse_args(argv)
    doc = validate(Path(args.data), seed=args.seed, noise=not args.no_noise)
    doc["noise"] = not args.no_noise
    print(json.dumps(doc["summary"], indent=2))
    Path(args.out).write_text(json.dumps(doc, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
