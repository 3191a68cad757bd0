"""``export --verify`` does not trust the folder it checks (issue: no silent
wrong answer): the documented tolerances, check.c must pass, every name and
path of the manifest checked as ``--name`` is, a non-manifest refused with one
line; the replay runs in a child process with a time limit; the record's
length and the single-precision criterion reach the user."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from piezocantilever.cli.main import main
from piezocantilever.export import export, verify
from piezocantilever.export.c_host import ReplayError
from piezocantilever.export.manifest import load_manifest

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """One good estimator export (double precision); tests copy it."""
    import warnings

    from piezocantilever import presets
    from piezocantilever.export import design_estimator
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = design_estimator(presets.prc400(), estimator="kalman", rate_hz=100e3)
    out = tmp_path_factory.mktemp("good") / "port"
    export(d, out=out, targets=("c", "json"), n_samples=600)
    return out


@pytest.fixture
def port(folder, tmp_path):
    import shutil
    dst = tmp_path / "port"
    shutil.copytree(folder, dst)
    return dst


def _manifest(port):
    return json.loads((port / "manifest.json").read_text())


def _write_manifest(port, man):
    (port / "manifest.json").write_text(json.dumps(man))


def _scale_first_coefficient(port, factor):
    """Multiply the first non-zero literal of the C modal table by ``factor``."""
    import re
    p = port / "pc_force.c"
    text = p.read_text()
    i = text.index("pc_force_TRI[")
    lit = re.compile(r"-?\d\.\d+(?:e[-+]\d+)?")
    m = lit.search(text, text.index("{", i))
    while float(m.group()) == 0.0:
        m = lit.search(text, m.end())
    text = text[:m.start()] + repr(float(m.group()) * factor) + text[m.end():]
    p.write_text(text)


def test_the_folder_tolerance_is_not_trusted(cc, port, capsys):
    man = _manifest(port)
    man["tolerance"] = 1.0
    _write_manifest(port, man)
    _scale_first_coefficient(port, 1.5)
    code, out, err = _run(capsys, "export", "--verify", str(port))
    assert code == 1
    assert "agreement FAIL (tolerance 1e-12 of full scale)" in out
    assert "documented 1e-12" in err


def test_a_failing_check_c_fails_the_verification(cc, port, capsys):
    p = port / "check.c"
    p.write_text(p.read_text().replace("return worst <= tol ? 0 : 1;", "return 1;"))
    code, out, err = _run(capsys, "export", "--verify", str(port))
    assert code == 1
    assert "check.c: None" not in out and "check.c: FAIL (exit status 1)" in out
    assert "check.c failed (exit status 1)" in err


def test_a_lying_check_c_fails_the_verification(cc, port):
    p = port / "check.c"
    p.write_text(p.read_text().replace(
        'printf("max relative error %.6e', 'worst = 0.5 * worst; printf("max relative error %.6e'))
    _scale_first_coefficient(port, 1.0 + 1e-9)  # a real error for it to misreport
    rep = verify(port, batches=1, steps_per_batch=10)
    assert not rep.passed and any("check.c reports" in f for f in rep.failures)


@pytest.mark.parametrize("edit,match", [
    (lambda m: m.update(name="../../x/pc_force"), "name"),
    (lambda m: m.update(name="pc_force\n"), "not a C identifier"),
    (lambda m: m.update(state=[["x\n", "real", 1]]), "C identifier"),
    (lambda m: m.update(outputs=[]), "outputs = \\[\\]"),
    (lambda m: m.pop("kind"), "kind = None"),
    (lambda m: m.update(kind="oven"), "kind = 'oven'"),
    (lambda m: m.update(precision=["double"]), "precision"),
    (lambda m: m.update(inputs=["voltage_v", "../etc"]), "inputs"),
    (lambda m: m.update(state=[["x", "real", -3]]), "count of state member x"),
    (lambda m: m.update(state=[["x;system", "real", 1]]), "C identifier"),
    (lambda m: m.update(files=["../outside.c"]), "plain file name"),
    (lambda m: m.update(n_states=True), "n_states"),
    (lambda m: m.update(format="other"), "not an export manifest"),
    (lambda m: m.update(targets="c"), "targets"),
])
def test_hostile_manifests_are_refused_with_one_line(port, capsys, edit, match):
    man = _manifest(port)
    edit(man)
    _write_manifest(port, man)
    code, out, err = _run(capsys, "export", "--verify", str(port))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and "error:" in lines[0]
    assert __import__("re").search(match, lines[0]), lines[0]
    assert "Traceback" not in err


@pytest.mark.parametrize("text", ["[]", "[1, 2]", "{}", "null", "\"x\"", "{\"kind\": 1}",
                                  "not json", "\udcff"])
def test_non_manifests_are_refused(port, capsys, text):
    (port / "manifest.json").write_bytes(text.encode("utf-8", "surrogateescape"))
    code, _, err = _run(capsys, "export", "--verify", str(port))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "manifest" in err


def test_a_port_linked_out_of_the_folder_is_refused(port, tmp_path, capsys):
    outside = tmp_path / "elsewhere.c"
    outside.write_text((port / "pc_force.c").read_text())
    (port / "pc_force.c").unlink()
    (port / "pc_force.c").symlink_to(outside)
    code, _, err = _run(capsys, "export", "--verify", str(port))
    assert code == 2 and "is not a file of the folder" in err


def _hang(port):
    p = port / "pc_force.c"
    text = p.read_text()
    i = text.index("pc_force_step(pc_force_state *s")
    j = text.index("{", i) + 1
    p.write_text(text[:j] + "\n    for (;;) {\n        s->held = 1 - s->held;\n    }\n"
                 + text[j:])


def test_a_step_that_never_returns_is_stopped(cc, port):
    _hang(port)
    t0 = time.monotonic()
    with pytest.raises(ReplayError, match="time limit of 2 s"):
        verify(port, timeout=2.0, batches=1, steps_per_batch=10)
    assert time.monotonic() - t0 < 60


def _replays_under(pid: int) -> list[str]:
    """The replay children among the descendants of ``pid`` (not those of a
    test running beside this one)."""
    found = subprocess.run(["pgrep", "-f", "pc-verify-.*/replay "], capture_output=True,
                           text=True).stdout.split()
    mine = []
    for kid in found:
        p = kid
        while p not in ("0", "1", str(pid)):
            try:
                with open(f"/proc/{p}/stat") as fh:
                    p = fh.read().rsplit(")", 1)[1].split()[1]
            except OSError:
                break
        if p == str(pid):
            mine.append(kid)
    return mine


def test_sigterm_stops_verify_of_a_hanging_step(cc, port):
    _hang(port)
    env = dict(os.environ, PYTHONPATH=SRC)
    proc = subprocess.Popen([sys.executable, "-c",
                             "import sys; from piezocantilever.cli.main import main; "
                             f"sys.exit(main(['export', '--verify', {str(port)!r}]))"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    kids = []
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and proc.poll() is None:
            # wait until the replay child spins (the compiler has finished)
            kids = _replays_under(proc.pid)
            if kids:
                break
            time.sleep(0.2)
        assert kids, "the replay child never started"
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0
    time.sleep(0.5)
    for pid in kids:  # the child went with it
        with pytest.raises(ProcessLookupError):
            os.kill(int(pid), 0)


def test_a_constructor_in_the_folder_runs_outside_the_verifier(cc, port):
    p = port / "pc_force.c"
    p.write_text(p.read_text() + "\n#include <stdlib.h>\n"
                 "__attribute__((constructor)) static void boom(void)\n{\n    abort();\n}\n")
    with pytest.raises(Exception) as info:  # the verifier survives to say so
        verify(port, batches=1, steps_per_batch=10)
    assert "replay program failed" in str(info.value) or "does not compile" in str(info.value)


def test_load_manifest_returns_columns_the_kind_implies(port):
    man = load_manifest(port)
    assert man["inputs"] == ["voltage_v", "base_position_m"]
    assert man["outputs"] == ["force_estimate_n"]


def test_without_check_c_the_replay_decides_and_says_so(cc, port):
    (port / "check.c").unlink()
    rep = verify(port, batches=1, steps_per_batch=10)
    assert rep.passed and any("check.c did not run" in w for w in rep.warnings)


def test_vectors_that_are_not_a_file_are_refused(port, capsys):
    (port / "test_vectors.csv").unlink()
    os.mkfifo(port / "test_vectors.csv")
    code, _, err = _run(capsys, "export", "--verify", str(port))
    assert code == 2 and "is not a file of the folder" in err


_GOOD = {"format": "piezocantilever-export", "format_version": 1, "name": "pc_force",
         "kind": "estimator", "precision": "double", "base_input": "position", "n_states": 3,
         "inputs": ["voltage_v", "base_position_m"], "outputs": ["force_estimate_n"],
         "state": [["x", "real", 3], ["last", "real", 1]], "files": ["pc_force.c"],
         "targets": ["c"]}

try:
    from hypothesis import given, settings
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover
    given = None

if given is not None:
    _json = st.recursive(st.none() | st.booleans() | st.integers() | st.floats()
                         | st.text(max_size=12),
                         lambda inner: st.lists(inner, max_size=4)
                         | st.dictionaries(st.text(max_size=6), inner, max_size=4),
                         max_leaves=12)

    @settings(max_examples=150, deadline=None)
    @given(key=st.sampled_from(sorted(_GOOD)), value=_json)
    def test_any_field_value_is_accepted_or_refused_with_one_line(key, value):
        from piezocantilever.errors import ExportError
        from piezocantilever.export.manifest import validate_manifest
        man = dict(_GOOD, **{key: value})
        try:
            out = validate_manifest(man)
        except ExportError as exc:
            assert "\n" not in str(exc).strip()
        else:  # accepted only with the form the writer gives it
            assert out["inputs"] == _GOOD["inputs"] and out["outputs"] == _GOOD["outputs"]
            assert all(Path(f).name == f for f in out["files"])
