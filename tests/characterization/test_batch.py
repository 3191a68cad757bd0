"""Batches: curve ids and positions, failed rows, streamed results, resume,
Dask, bad files (docs/theory.md section 18)."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from piezocantilever.characterization import FitOptions, identify_many
from piezocantilever.cli.main import main
from synthetic import curve

AFM = Path(__file__).resolve().parents[1] / "data" / "afm"
OPTS = FitOptions(model="hertz", tip_radius=5e-6)
E_TRUE = 2e3  # reduced modulus of the synthetic curves [Pa] (synthetic.curve)


def _write_csv(path: Path, *, seed=0, position=None, n=400) -> None:
    """A force-route record of Hertz's law (E* = 2 kPa, R = 5 um, k = 0.02 N/m)."""
    a, f, _, _ = curve(seed=seed, n_app=n, n_ret=n)
    cols = {"force_n": f, "base_position_m": a}
    if position is not None:
        cols["position_x_m"] = np.full(a.size, position[0])
        cols["position_y_m"] = np.full(a.size, position[1])
    pd.DataFrame(cols).to_csv(path, index=False)


def _run(argv, capsys):
    rc = main(argv)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


# -- the contract: ids and positions ---------------------------------------------
def test_ids_and_positions_of_csv_hdf5_and_failed_rows(tmp_path):
    import h5py
    d = tmp_path / "d"
    d.mkdir()
    _write_csv(d / "a.csv", seed=1, position=(1e-6, 2e-6))
    _write_csv(d / "b.csv", seed=2)
    # a record whose force never rises: read, placed, refused
    pd.DataFrame({"force_n": np.zeros(800), "base_position_m": np.linspace(0, 4e-6, 800),
                  "position_x_m": 3e-6, "position_y_m": 4e-6}).to_csv(d / "flat.csv",
                                                                      index=False)
    with h5py.File(d / "map.h5", "w") as h:
        for i in range(3):
            a, f, _, _ = curve(seed=10 + i, n_app=400, n_ret=400)
            g = h.create_group(f"curve_{i:02d}")
            g.create_dataset("force", data=f).attrs["unit"] = "N"
            g.create_dataset("base_position", data=a).attrs["unit"] = "m"
            g.attrs["position_x"], g.attrs["position_y"] = 5e-6 * i, -1e-6
    res = identify_many(d, None, OPTS, spring_constant=0.02, show_progress=False)
    rows = res.rows
    assert list(rows["curve_id"]) == ["a.csv:0", "b.csv:0", "flat.csv:0", "map.h5:0",
                                      "map.h5:1", "map.h5:2"]
    assert rows["position_x"][0] == 1e-6 and rows["position_y"][0] == 2e-6
    assert np.isnan(rows["position_x"][1]) and np.isnan(rows["position_y"][1])
    assert rows["status"][2].startswith("failed") and rows["position_x"][2] == 3e-6
    assert list(rows["position_x"][3:]) == [0.0, 5e-6, 1e-5]
    ok = res.ok_mask()
    assert ok.sum() == 5
    assert np.allclose(rows["reduced_modulus"][ok], E_TRUE, rtol=0.05)
    # the in-memory curves carry the same ids, and the fitted points
    assert [c.info["curve_id"] for c in res.curves] == list(rows["curve_id"])
    ident = res.identification("map.h5:1")
    assert ident.n_points > 0 and ident.info["position_m"] == [5e-6, -1e-6]


def test_a_position_column_must_be_constant_and_paired(tmp_path):
    from piezocantilever.characterization import read_curves
    from piezocantilever.errors import InputError
    a, f, _, _ = curve(n_app=100, n_ret=100)
    pd.DataFrame({"force_n": f, "base_position_m": a,
                  "position_x_m": np.arange(a.size) * 1e-9,
                  "position_y_m": 0.0}).to_csv(tmp_path / "c.csv", index=False)
    with pytest.raises(InputError, match="one grid position"):
        read_curves(tmp_path / "c.csv")
    pd.DataFrame({"force_n": f, "base_position_m": a,
                  "position_x_m": 0.0}).to_csv(tmp_path / "c.csv", index=False)
    with pytest.raises(InputError, match="needs both"):
        read_curves(tmp_path / "c.csv")


def test_force_map_ids_and_positions_come_from_its_metadata(tmp_path):
    pytest.importorskip("afmformats")
    import afmformats
    path = AFM / "fmt-jpk-fd_map-data-reference-points.jpk-force-map"
    res = identify_many(path, None, OPTS, show_progress=False)
    group = afmformats.load_data(path)
    assert list(res.rows["curve_id"]) == [f"{path.name}:{i}" for i in range(len(group))]
    assert list(res.rows["position_x"]) == [d.metadata["position x"] for d in group]
    assert list(res.rows["position_y"]) == [d.metadata["position y"] for d in group]


# -- bad files: one line each, a failed row, the batch goes on ----------------------
def _bad_files(d: Path) -> dict:
    good = (AFM / "fmt-jpk-fd_spot3-0192.jpk-force").read_bytes()
    flipped = bytearray(good)
    for i in range(len(good) // 3, len(good) // 3 + 200):
        flipped[i] ^= 0xFF
    files = {"empty.jpk-force": b"", "half.jpk-force": good[:len(good) // 2],
             "text.jpk-force": b"time,force\n0,1\n", "flipped.jpk-force": bytes(flipped)}
    for name, data in files.items():
        (d / name).write_bytes(data)
    with zipfile.ZipFile(d / "zip.jpk-force", "w") as z:
        z.writestr("a.txt", "x")
    return files


def _corrupt_h5(path: Path) -> None:
    import h5py
    a, f, _, _ = curve(n_app=2000, n_ret=2000)
    with h5py.File(path, "w") as h:
        h.create_dataset("force", data=f, compression="gzip", chunks=(500,)).attrs["unit"] = "N"
        h.create_dataset("base_position", data=a).attrs["unit"] = "m"
        h.attrs["spring_constant"] = 0.02
        off = h["force"].id.get_chunk_info(1).byte_offset
    data = bytearray(path.read_bytes())
    for i in range(off + 10, off + 60):
        data[i] ^= 0x5A
    path.write_bytes(bytes(data))


def test_bad_files_in_a_folder_are_failed_rows_and_the_batch_goes_on(tmp_path, capsys):
    pytest.importorskip("afmformats")
    d = tmp_path / "d"
    d.mkdir()
    _write_csv(d / "good1.csv", seed=1)
    _write_csv(d / "good2.csv", seed=2)
    _bad_files(d)
    _corrupt_h5(d / "broken.h5")
    rc, out, err = _run(["characterize", "--data", str(d), "--model", "hertz",
                         "--tip-radius", "5e-6", "--spring-constant", "0.02", "--out",
                         str(tmp_path / "o"), "--json"], capsys)
    assert rc == 0, err
    assert "Traceback" not in err and err.strip() == ""
    table = pd.read_csv(tmp_path / "o" / "curves.csv")
    status = dict(zip(table["curve_id"], table["status"]))
    assert status["good1.csv:0"] == "ok" and status["good2.csv:0"] == "ok"
    for name in ("empty.jpk-force", "half.jpk-force", "text.jpk-force", "flipped.jpk-force",
                 "zip.jpk-force", "broken.h5"):
        s = status[f"{name}:0"]
        assert s.startswith("failed: ") and name in s and "\n" not in s, s
    assert "damaged" in status["broken.h5:0"]
    assert json.loads(out)["summary"]["n_failed"] == 6


@pytest.mark.parametrize("name", ["empty.jpk-force", "half.jpk-force", "text.jpk-force",
                                  "flipped.jpk-force", "zip.jpk-force"])
def test_one_bad_afm_file_is_a_one_line_refusal(tmp_path, capsys, name):
    pytest.importorskip("afmformats")
    _bad_files(tmp_path)
    rc, out, err = _run(["characterize", "--data", str(tmp_path / name), "--out",
                         str(tmp_path / "o"), "--tip-radius", "5e-6"], capsys)
    assert rc == 2
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1 and name in err


def test_afmformats_errors_deriving_from_baseexception_are_caught(tmp_path, monkeypatch):
    pytest.importorskip("afmformats")
    import afmformats
    import afmformats.errors as ae
    from piezocantilever.characterization import read_curves
    from piezocantilever.errors import InputError
    assert not issubclass(ae.MissingMetaDataError, Exception)  # why the explicit catch

    def missing(path, **kw):
        raise ae.MissingMetaDataError(["spring constant"], "no spring constant")
    monkeypatch.setattr(afmformats, "load_data", missing)
    (tmp_path / "x.jpk-force").write_bytes(b"PK")
    with pytest.raises(InputError, match="x.jpk-force: afmformats cannot read it"):
        read_curves(tmp_path / "x.jpk-force")


def test_a_txt_record_is_read_as_csv_not_handed_to_afmformats(tmp_path):
    from piezocantilever.characterization import read_curves
    from piezocantilever.errors import InputError
    _write_csv(tmp_path / "c.txt")
    raws = read_curves(tmp_path / "c.txt")
    assert len(raws) == 1 and "force" in raws[0].columns
    (tmp_path / "junk.txt").write_text("hello world\n")
    with pytest.raises(InputError, match="junk.txt: needs one of the columns.*nor is it an AFM"):
        read_curves(tmp_path / "junk.txt")


@pytest.mark.parametrize("inside", ["same", "sub", "file"])
def test_out_inside_the_data_folder_is_refused(tmp_path, capsys, inside):
    d = tmp_path / "d"
    d.mkdir()
    _write_csv(d / "a.csv")
    _write_csv(d / "b.csv", seed=1)
    data, out = {"same": (d, d), "sub": (d, d / "o"), "file": (d / "a.csv", d)}[inside]
    rc, _, err = _run(["characterize", "--data", str(data), "--out", str(out),
                       "--tip-radius", "5e-6", "--spring-constant", "0.02"], capsys)
    assert rc == 2 and "inside the data folder" in err
    assert sorted(p.name for p in d.iterdir()) == ["a.csv", "b.csv"] + (
        [] if inside != "sub" else [])


# -- streaming, resume, summarize-only ---------------------------------------------
def _folder(d: Path, n: int) -> None:
    d.mkdir()
    for i in range(n):
        _write_csv(d / f"c{i:04d}.csv", seed=i, position=(1e-6 * (i % 10), 1e-6 * (i // 10)),
                   n=60)


def test_a_resumed_run_keeps_the_rows_done_and_gives_the_same_table(tmp_path):
    d = tmp_path / "d"
    _folder(d, 12)
    whole = identify_many(d, None, OPTS, spring_constant=0.02, workers=1, show_progress=False,
                          results=tmp_path / "whole.csv")
    # an interrupted run: the rows of the first 5 files, then a line cut short
    lines = (tmp_path / "whole.csv").read_text().splitlines(keepends=True)
    (tmp_path / "part.csv").write_text("".join(lines[:6]) + lines[6][:40])
    res = identify_many(d, None, OPTS, spring_constant=0.02, workers=1, show_progress=False,
                        results=tmp_path / "part.csv", resume=True)
    assert res.extra["resumed_files"] == 5
    for name in whole.rows:
        a, b = whole.rows[name], res.rows[name]
        assert list(a) == list(b) if a.dtype == object else np.array_equal(a, b, equal_nan=True)
    assert res.summary() == whole.summary() | {"resumed_files": 5}
    # a file that changed is done again
    _write_csv(d / "c0000.csv", seed=99, n=60)
    again = identify_many(d, None, OPTS, spring_constant=0.02, workers=1, show_progress=False,
                          results=tmp_path / "part.csv", resume=True)
    assert again.extra["resumed_files"] == 11
    assert again.rows["reduced_modulus"][0] != whole.rows["reduced_modulus"][0]


@pytest.mark.slow
def test_cli_resume_and_summarize_only(tmp_path, capsys):
    d = tmp_path / "d"
    _folder(d, 10)
    o = tmp_path / "o"
    argv = ["characterize", "--data", str(d), "--tip-radius", "5e-6", "--spring-constant",
            "0.02", "--out", str(o), "--json"]
    rc, out, err = _run(argv, capsys)
    assert rc == 0, err
    first = json.loads(out)["summary"]
    assert not (o / "curves.partial.csv").exists()
    (o / "summary.json").unlink()
    rc, out, err = _run(argv + ["--summarize-only"], capsys)
    assert rc == 0, err
    assert json.loads((o / "summary.json").read_text())["summary"]["n_ok"] == first["n_ok"]
    rc, out, err = _run(argv + ["--resume"], capsys)
    assert rc == 0, err
    assert json.loads(out)["summary"]["resumed_files"] == 10


def test_resume_under_other_options_redoes_every_curve(tmp_path):
    d = tmp_path / "d"
    _folder(d, 3)
    r = tmp_path / "r.csv"
    identify_many(d, None, OPTS, spring_constant=0.02, show_progress=False, results=r)
    res = identify_many(d, None, FitOptions(model="hertz", tip_radius=4e-6),
                        spring_constant=0.02, show_progress=False, results=r, resume=True)
    assert res.extra["resumed_files"] == 0 and res.n_curves == 3


# -- Dask ---------------------------------------------------------------------------
@pytest.mark.slow
def test_dask_local_cluster_gives_the_serial_rows_bit_for_bit(tmp_path):
    distributed = pytest.importorskip("distributed")
    d = tmp_path / "d"
    _folder(d, 10)
    serial = identify_many(d, None, OPTS, spring_constant=0.02, workers=1,
                           show_progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        on_dask = identify_many(d, None, OPTS, spring_constant=0.02,
                                scheduler=cluster.scheduler_address, show_progress=False,
                                results=tmp_path / "r.csv")
    for name in serial.rows:
        a, b = serial.rows[name], on_dask.rows[name]
        if a.dtype == object:
            assert list(a) == list(b)
        else:
            assert np.array_equal(a, b, equal_nan=True), name


# -- scale: 2,000 curves, an interrupt at half, a resume ----------------------------
def _archive(d: Path, n_files: int = 20, per_file: int = 100) -> None:
    """Force maps as HDF5 files of one group per curve (60 + 60 samples each)."""
    import h5py
    d.mkdir()
    rng = np.random.default_rng(0)
    for i in range(n_files):
        with h5py.File(d / f"map{i:02d}.h5", "w") as h:
            for j in range(per_file):
                a, f, _, _ = curve(seed=int(rng.integers(1 << 31)), n_app=60, n_ret=60,
                                   E_star=E_TRUE * (1 + 0.2 * rng.standard_normal()))
                g = h.create_group(f"c{j:03d}")
                g.create_dataset("force", data=f).attrs["unit"] = "N"
                g.create_dataset("base_position", data=a).attrs["unit"] = "m"
                g.attrs["position_x"], g.attrs["position_y"] = 1e-6 * j, 1e-6 * i


@pytest.mark.slow
def test_2000_curves_interrupted_at_half_then_resumed_give_the_same_summary(tmp_path,
                                                                         monkeypatch):
    from piezocantilever.characterization import results_file
    d = tmp_path / "d"
    _archive(d)
    opts = FitOptions(model="hertz", tip_radius=5e-6, baseline="offset")
    kw = dict(spring_constant=0.02, workers=2, show_progress=False)
    whole = identify_many(d, None, opts, results=tmp_path / "whole.csv", **kw)
    assert whole.n_curves == 2000 and whole.summary()["n_ok"] >= 1900

    real = results_file.ResultsWriter.write_many
    written = []

    def interrupted(self, rows):
        if sum(written) >= 1000:
            raise KeyboardInterrupt
        written.append(len(rows))
        real(self, rows)
    monkeypatch.setattr(results_file.ResultsWriter, "write_many", interrupted)
    with pytest.raises(KeyboardInterrupt):
        identify_many(d, None, opts, results=tmp_path / "run.csv", **kw)
    monkeypatch.setattr(results_file.ResultsWriter, "write_many", real)
    partial = pd.read_csv(tmp_path / "run.csv")
    assert len(partial) == 1000  # whole files, every line complete
    resumed = identify_many(d, None, opts, results=tmp_path / "run.csv", resume=True, **kw)
    assert resumed.extra["resumed_files"] == 10
    assert resumed.summary() == whole.summary() | {"resumed_files": 10}
    assert np.array_equal(resumed.rows["reduced_modulus"], whole.rows["reduced_modulus"],
                          equal_nan=True)


def test_the_properties_reader_reads_what_jprops_reads():
    jprops = pytest.importorskip("jprops")
    import io
    import zipfile as zf
    from piezocantilever.characterization.afm import load_properties
    n = 0
    for path in sorted(AFM.glob("*.jpk-*")):
        with zf.ZipFile(path) as z:
            for name in z.namelist():
                if name.endswith(".properties"):
                    assert load_properties(z.open(name)) == jprops.load_properties(z.open(name))
                    n += 1
    assert n > 30
    text = ("a=1\n b : 2\\\n   3\n#c\n!d\nkey\\ with\\:colon = v\\u0041\\n\nk\\\\\nempty\n"
            "x y z\n\tt\t=\t4  \n").encode("latin-1")
    assert load_properties(io.BytesIO(text)) == jprops.load_properties(io.BytesIO(text))
    # escapes without continued lines, and backslashes at line ends
    for text in ("a=1\nb\\:c=2\n#x\n  k\\ e y = v\\u0041\\t\n", "x=1\\\\\ny=2\n",
                 "p=q\\\\\\\n r\n", "a\\=b\n", "k=\\\\\n", "t=18\\:33\\:25\n",
                 # plain lines and the forms next to them
                 "a=1\nb=2=3\n=4\n#c=5\n!d\ne\n", ":v\nk=1\n", "a:b\nc=1\n", "k v\nc=1\n",
                 " k=v\n", "k =v\n", "k= v\nm=\n", "k\tv=1\n", "a=1\n\n\nb=2",
                 "k=1\n  e\\:f = v\n", "#c\\d\nk=1\n", " \\#x=1\nk=2\n", "a\\ b=1\nc=2\n",
                 "  # c\\d\nk=1\n", "t=18\\:33\nk= 1\n"):
        data = text.encode("latin-1")
        assert load_properties(io.BytesIO(data)) == jprops.load_properties(io.BytesIO(data))


@pytest.mark.slow
def test_ctrl_c_keeps_the_rows_done_and_resume_finishes(tmp_path):
    """SIGINT to the command's process group (Ctrl-C) mid-run: exit 130, a
    valid results file, and --resume gives the table of a whole run."""
    import os
    import signal
    import subprocess
    import sys
    import time
    d = tmp_path / "d"
    _folder(d, 40)
    o = tmp_path / "o"
    argv = [sys.executable, "-m", "piezocantilever.cli.main", "characterize", "--data", str(d),
            "--tip-radius", "5e-6", "--spring-constant", "0.02", "--out", str(o),
            "--workers", "2"]
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2] / "src"))
    # Ctrl-C as at a terminal: not ignored, even when the suite runs in the background
    proc = subprocess.Popen(argv, env=env, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    journal = o / "curves.partial.csv"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_file() and journal.read_text().count("\n") > 5:
            break
        time.sleep(0.05)
    if proc.poll() is not None:
        pytest.skip("the run ended before it could be interrupted")
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:  # a hang: fail, and leave no process behind
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the interrupted run did not end within 120 s")
    assert proc.returncode == 130 and "--resume" in err and "Traceback" not in err, err
    done = pd.read_csv(journal)
    assert 5 <= len(done) < 40 and set(done["status"]) == {"ok"}
    rc = subprocess.run(argv + ["--resume", "--json"], env=env, capture_output=True, text=True)
    assert rc.returncode == 0, rc.stderr
    summary = json.loads(rc.stdout)["summary"]
    assert summary["n_curves"] == 40 and summary["resumed_files"] == len(done)
    whole = identify_many(d, None, OPTS, spring_constant=0.02, workers=1, show_progress=False)
    table = pd.read_csv(o / "curves.csv")
    assert list(table["curve_id"]) == list(whole.rows["curve_id"])
    assert np.array_equal(table["reduced_modulus_pa"].to_numpy(),
                          whole.rows["reduced_modulus"], equal_nan=True)


def _jpk_without_spring_constant(path: Path) -> None:
    """A JPK test file with its force conversion (the spring constant) removed."""
    import re
    src = AFM / "fmt-jpk-fd_spot3-0192.jpk-force"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(path, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename.endswith(".properties"):
                lines = [ln for ln in data.decode("latin-1").splitlines()
                         if not re.search(r"conversion-set\.conversion\.force\.|springConstant",
                                          ln)]
                data = ("\n".join(lines) + "\n").encode("latin-1")
            zout.writestr(item, data)


def test_a_jpk_without_a_spring_constant_is_a_one_line_refusal(tmp_path, capsys):
    pytest.importorskip("afmformats")
    _jpk_without_spring_constant(tmp_path / "nok.jpk-force")
    rc, _, err = _run(["characterize", "--data", str(tmp_path / "nok.jpk-force"), "--out",
                       str(tmp_path / "o"), "--tip-radius", "5e-6"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "nok.jpk-force" in err and "spring constant" in err


def test_summarize_only_refuses_a_file_that_is_not_a_results_file(tmp_path, capsys):
    o = tmp_path / "o"
    o.mkdir()
    (o / "curves.csv").write_text("curve_id,reduced_modulus_pa\na.csv:0,banana\n")
    d = tmp_path / "d"
    _folder(d, 2)
    rc, _, err = _run(["characterize", "--data", str(d), "--out", str(o), "--tip-radius",
                       "5e-6", "--summarize-only"], capsys)
    assert rc == 2 and "not a results file" in err and "Traceback" not in err


def test_a_glob_names_each_curve_by_its_path_below_the_fixed_part(tmp_path):
    for sub in ("run1", "run2"):
        (tmp_path / "d" / sub).mkdir(parents=True)
        _write_csv(tmp_path / "d" / sub / "a.csv", seed=len(sub), n=100)
    (tmp_path / "d" / "run1" / "notes.txt").write_text("not a record\n")
    res = identify_many(f"{tmp_path}/d/**/*.csv", None, OPTS, spring_constant=0.02,
                        show_progress=False)
    assert list(res.rows["curve_id"]) == ["run1/a.csv:0", "run2/a.csv:0"]
    from piezocantilever.characterization import IdentificationError
    with pytest.raises(IdentificationError, match="matches no record files"):
        identify_many(f"{tmp_path}/d/*.jpk-force", None, OPTS, show_progress=False)
