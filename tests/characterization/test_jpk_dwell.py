"""Dwell protocols in JPK files (issue 22.2b, docs/theory.md section 13).

A recorded JPK curve (tests/data/afm/fmt-jpk-fd_spot3-0192) gets a pause
segment put between its extend and retract, written as the instrument
writes its files (tests/characterization/jpk_pause.py). afmformats, an
independent reader, must see the protocol the file declares; ours must
label the segments by their declared styles, not by their order; and the
modulus of the recorded extend must stay nanite's on the untouched file.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

afmformats = pytest.importorskip("afmformats")

from jpk_pause import SOURCE, write_with_pause  # noqa: E402

from piezocantilever import presets  # noqa: E402
from piezocantilever.characterization import FitOptions, identify_file, read_curves  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
HERTZ = FitOptions(model="hertz", tip_radius=10e-6, poisson=0.5)

# protocol -> (writer options, afmformats' imaging mode, the segments' labels)
CASES = {
    "creep at constant force with modulations": (
        dict(hold="force"), "creep-compliance", ["approach", "dwell", "retract"]),
    "stress relaxation after a pause before the extend": (
        dict(hold="height", pre_pause=0.2), "stress-relaxation",
        ["approach", "approach", "dwell", "retract"]),
    "extend and hold, no retract": (
        dict(retract=False), "force-distance", ["approach", "dwell"]),
}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("dwell")
    out = {}
    for i, (name, (opts, _, _)) in enumerate(CASES.items()):
        path = root / f"dwell{i}.jpk-force"
        out[name] = path, write_with_pause(path, **opts)
    return out


@pytest.mark.parametrize("name", CASES)
def test_the_written_file_is_the_protocol_it_declares(files, name):
    # afmformats reads it as a JPK record of that protocol, sample for sample
    path, info = files[name]
    _, mode, _ = CASES[name]
    rec = afmformats.load_data(path)[0]
    assert rec.metadata["imaging mode"] == mode
    assert np.bincount(rec["segment"]).tolist() == info["counts"]


@pytest.mark.parametrize("name", CASES)
def test_segments_are_labelled_by_their_declared_styles(files, name):
    path, info = files[name]
    _, _, labels = CASES[name]
    (raw,) = read_curves(path)
    expected = np.repeat(labels, info["counts"])
    assert raw.columns["segment"].tolist() == expected.tolist()


@pytest.fixture(scope="module")
def V():
    spec = importlib.util.spec_from_file_location(
        "validate_characterization", ROOT / "benchmarks" / "validate_characterization.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def original(V):
    pytest.importorskip("nanite")
    (d,) = [d for n, _, d in V.load_curves(SOURCE.parent) if n.startswith(SOURCE.name)]
    return d


@pytest.mark.parametrize("name", CASES)
def test_the_extend_keeps_its_modulus_whatever_follows_it(files, name, V, original):
    # nanite on the untouched file is the reference; before the segments
    # were read by style, the pause before the extend was taken for the
    # approach and the curve refused as "no contact reached"
    path, _ = files[name]
    r = identify_file(path, presets.prc400(), HERTZ)
    assert r.ok, r.status
    E = r.values["youngs_modulus"]
    E_ref = V.nanite_fit(original, weight_cp=r.info["contact_weight_m"])["E"]
    assert abs(E / E_ref - 1.0) < 0.05, (E, E_ref)
    if "dwell" in CASES[name][2] and "retract" in CASES[name][2]:
        assert any("dwell" in n for n in r.notes)


@pytest.mark.parametrize("name", CASES)
def test_without_labels_the_stage_motion_gives_the_same_segments(files, name):
    # the same records with their labels dropped (a CSV export, say): the
    # approach ends where the extend ends, the hold is a dwell, the retract
    # starts where the stage leaves (within the turnaround's lag)
    from piezocantilever.characterization.segments import split_segments
    path, info = files[name]
    _, _, labels = CASES[name]
    (raw,) = read_curves(path)
    segs = split_segments(raw.columns["base_position"])
    ends = np.cumsum(info["counts"])
    n_app = int(ends[labels.index("dwell") - 1])
    assert abs(segs.approach[1] - n_app) <= 10, segs
    assert segs.has_dwell
    if "retract" in labels:
        assert abs(segs.retract[0] - ends[-2]) <= 20, segs
    else:
        assert segs.retract == (ends[-1], ends[-1]), segs


def test_a_segment_style_the_reader_does_not_know_is_refused_by_name(files, tmp_path):
    import zipfile

    from piezocantilever.errors import InputError
    path, _ = files["creep at constant force with modulations"]
    odd = tmp_path / "odd.jpk-force"
    with zipfile.ZipFile(path) as z, zipfile.ZipFile(odd, "w") as w:
        for name in z.namelist():
            data = z.read(name)
            if name == "segments/1/segment-header.properties":
                data = data.replace(b"style=pause", b"style=modulation")
            w.writestr(name, data)
    with pytest.raises(InputError, match=r"odd.jpk-force: curve 0 has a segment of style "
                                         r"'modulation'"):
        read_curves(odd)


def _drop_pause_style(m):
    h = "segments/1/segment-header.properties"
    m[h] = b"\n".join(x for x in m[h].split(b"\n") if not x.endswith(b"style=pause"))


def _swap_extend_retract(m):
    for k in [k for k in m if k.endswith("segment-header.properties")]:
        m[k] = (m[k].replace(b"style=extend", b"style=XX").replace(b"style=retract", b"style=extend")
                .replace(b"style=XX", b"style=retract"))


DAMAGE = {
    "a channel emptied": lambda m: m.__setitem__("segments/1/channels/vDeflection.dat", b""),
    "a channel cut mid-sample": lambda m: m.__setitem__(
        "segments/1/channels/vDeflection.dat", m["segments/1/channels/vDeflection.dat"][:-1]),
    "a header's point count zero": lambda m: m.__setitem__(
        "segments/1/segment-header.properties",
        m["segments/1/segment-header.properties"].replace(b"num-points=1000", b"num-points=0")),
    "a segment header missing": lambda m: m.pop("segments/1/segment-header.properties"),
    "a segment's style missing": _drop_pause_style,
    "every segment a pause": lambda m: [m.__setitem__(k, m[k].replace(b"=extend", b"=pause")
                                        .replace(b"=retract", b"=pause")) for k in list(m)
                                        if k.endswith("segment-header.properties")],
    "extend and retract swapped": _swap_extend_retract,
}


@pytest.mark.parametrize("damage", DAMAGE)
def test_a_damaged_dwell_file_gives_a_result_or_one_line_naming_it(files, tmp_path, damage):
    import zipfile

    from piezocantilever.errors import PiezocantileverError
    path, _ = files["creep at constant force with modulations"]
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    DAMAGE[damage](members)
    bad = tmp_path / "bad.jpk-force"
    with zipfile.ZipFile(bad, "w") as w:
        for name, data in members.items():
            w.writestr(name, data)
    try:
        r = identify_file(bad, presets.prc400(), HERTZ, raise_on_failure=False)
    except PiezocantileverError as exc:
        assert "bad.jpk-force" in str(exc) and "\n" not in str(exc)
    else:
        assert r.ok or r.status.startswith("failed: ")
