"""The force-map report in a real browser (headless Chromium): a real JPK
force map and QI map (tests/data/afm) through ``characterize --report``, and
a generated 2,000-curve map through ``BatchResult.report``.

The page is checked against ``curves.csv`` of the same run, read with
pandas: every curve is a row and a map cell, the counts are the CSV's, and
clicking a row or a cell shows that curve with its fitted values, whose
numbers (read back with pint from the text) are the CSV's. The browser's
console must hold no error.
"""

from __future__ import annotations

import math
import re
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

pd = pytest.importorskip("pandas")
pint = pytest.importorskip("pint")

ROOT = Path(__file__).resolve().parents[2]
AFM = ROOT / "tests" / "data" / "afm"
UREG = pint.UnitRegistry()


# -- helpers ------------------------------------------------------------------------
def load(browser, path: Path):
    browser.get_log("browser")  # drain what an earlier page left
    browser.get(path.resolve().as_uri())
    from selenium.webdriver.support.ui import WebDriverWait
    WebDriverWait(browser, 60).until(lambda d: d.execute_script(
        "const v = document.getElementById('curve-view');"
        "return v && v.dataset.curveId !== '' && document.querySelectorAll("
        "'#map [data-curve-id]').length > 0 && document.getElementById('map-plot').data;"))


def console_errors(browser) -> list:
    return [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]


def ids_of(df) -> list:
    col = "curve_id" if "curve_id" in df.columns else "source"
    return [str(v) for v in df[col]]


def csv_column(df, key: str, *, sd: bool = False) -> str | None:
    """The header of quantity ``key`` (or of its 1 sigma) in curves.csv."""
    for c in df.columns:
        if c.startswith(key + "_sd_") if sd else (c.startswith(key + "_")
                                                   and not c.startswith(key + "_sd_")):
            return c
    return None


def table_rows(browser) -> list:
    return browser.execute_script(
        "return Array.from(document.querySelectorAll('#curve-table tbody tr')).map(tr => "
        "({id: tr.dataset.curveId, status: tr.dataset.status, hidden: tr.hidden, "
        "cells: Array.from(tr.cells).map(td => [td.dataset.value, td.textContent])}));")


def quantity(text: str) -> tuple[float, float | None]:
    """(value, 1 sigma) in SI from ``'375.17 ± 0.64 Pa'`` or ``'0 N/m'``."""
    m = re.fullmatch(r"\s*([-+0-9.eE]+)(?:\s*±\s*([0-9.eE]+))?\s*(.*?)\s*", text)
    unit = m.group(3) or "dimensionless"
    v = UREG.Quantity(float(m.group(1)), unit).to_base_units().magnitude
    sd = None if m.group(2) is None else \
        UREG.Quantity(float(m.group(2)), unit).to_base_units().magnitude
    return v, sd


def check_view(browser, cid: str, df) -> str:
    """The curve view shows curve ``cid``: its values as curves.csv has them."""
    view = browser.find_element("id", "curve-view")
    assert view.get_attribute("data-curve-id") == cid
    row = df.iloc[ids_of(df).index(cid)]
    text = view.text
    assert cid in text
    if str(row["status"]).startswith("failed"):
        assert str(row["status"])[len("failed: "):] in text
        return text
    spans = browser.execute_script(
        "return Array.from(document.querySelectorAll('#curve-view .value')).map(s => "
        "[s.dataset.key, s.dataset.value, s.textContent]);")
    keys = {k for k, _, _ in spans}
    assert {"contact_point", "youngs_modulus", "reduced_modulus"} <= keys
    for key, exact, shown in spans:
        expected = float(row[csv_column(df, key)])
        assert float(exact) == pytest.approx(expected, rel=1e-12, abs=0.0)
        v, sd = quantity(shown)
        # the text is rounded to the uncertainty's second digit (or 4 digits)
        assert v == pytest.approx(expected, rel=5e-4, abs=0.051 * (sd or 0)), shown
        sd_col = csv_column(df, key, sd=True)
        if sd is not None and sd_col is not None:
            assert sd == pytest.approx(float(row[sd_col]), rel=0.05), shown
    assert "Pa" in text and "m" in text
    assert f"quality score {float(row['quality_score']):.2f}" in text
    flags = str(row["flags"])
    for flag in ([] if flags == "none" else flags.split(";")):
        assert flag in text
    # the plot got the curve's own points, downsampled
    n = browser.execute_script("return document.getElementById('curve-plot').data"
                               ".map(t => t.x.length);")
    assert 0 < sum(n[:3]) <= 510 and n[3] > 0 and n[4] > 0
    return text


def check_table_and_summary(browser, df):
    rows = table_rows(browser)
    assert [r["id"] for r in rows] == ids_of(df)
    failed = df["status"].str.startswith("failed").to_numpy()
    flagged = ~failed & (df["flags"] != "none").to_numpy()
    for r, st, fl, status in zip(rows, failed, flagged, df["status"]):
        assert r["status"] == ("failed" if st else "flagged" if fl else "ok")
        if st:  # a failed row shows its reason
            assert status[len("failed: "):] in r["cells"][-1][1]
    key = next(k for k in ("youngs_modulus", "reduced_modulus", "stiffness")
               if any(c.startswith(k + "_") for c in df.columns))
    shown = np.array([float(r["cells"][2][0]) if r["cells"][2][0] else math.nan for r in rows])
    np.testing.assert_array_equal(shown, df[csv_column(df, key)].to_numpy(float))
    score = np.array([float(r["cells"][4][0]) for r in rows])
    np.testing.assert_array_equal(score, df["quality_score"].to_numpy(float))
    s = browser.find_element("id", "run-summary")
    assert int(s.get_attribute("data-n-curves")) == len(df)
    assert int(s.get_attribute("data-n-failed")) == failed.sum()
    assert int(s.get_attribute("data-n-ok")) == (~failed).sum()
    assert int(s.get_attribute("data-n-flagged")) == flagged.sum()


def check_map(browser, df):
    cells = browser.execute_script("return Array.from(document.querySelectorAll("
                                   "'#map [data-curve-id]')).map(c => c.dataset.curveId);")
    have = df[[c for c in df.columns if c.startswith("position_x")][0]].notna().to_numpy()
    assert sorted(cells) == sorted(np.array(ids_of(df))[have])


def click(browser, selector: str):
    el = browser.find_element("css selector", selector)
    browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", el)
    el.click()


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("script", "img", "iframe", "link") and (a.get("src") or a.get("href")):
            self.refs.append((tag, a.get("src") or a.get("href")))


def self_contained(path: Path):
    p = _Tags()
    p.feed(path.read_text(encoding="utf-8"))
    assert p.refs == [], p.refs


# -- a real JPK force map and QI map, through the command line ----------------------
@pytest.fixture(scope="module", params=["fmt-jpk-fd_map-data-reference-points.jpk-force-map",
                                        "fmt-jpk-fd_2020.02.07-16.29.05.036.jpk-qi-data"])
def jpk_run(request, tmp_path_factory):
    pytest.importorskip("afmformats")
    pytest.importorskip("plotly")
    from piezocantilever.cli.main import main
    out = tmp_path_factory.mktemp("jpk")
    report = out / "report.html"
    status = main(["characterize", "--data", str(AFM / request.param), "--model", "hertz",
                   "--tip-radius", "10e-6", "--poisson", "0.5", "--out", str(out / "run"),
                   "--report", str(report), "--json"])
    assert status == 0
    return report, pd.read_csv(out / "run" / "curves.csv")


def test_real_jpk_map_report_in_the_browser(browser, jpk_run):
    report, df = jpk_run
    self_contained(report)
    load(browser, report)
    check_table_and_summary(browser, df)
    check_map(browser, df)
    ids = ids_of(df)
    # a table row, then a map cell, each shows its curve
    click(browser, f"#curve-table tr[data-curve-id='{ids[-1]}']")
    check_view(browser, ids[-1], df)
    click(browser, f"#map [data-curve-id='{ids[0]}']")
    check_view(browser, ids[0], df)
    assert console_errors(browser) == []


def test_real_map_positions_are_the_files_own(browser, jpk_run):
    pytest.importorskip("afmformats")
    import afmformats
    report, df = jpk_run
    name = ids_of(df)[0].split(":")[0]
    meta = [d.metadata for d in afmformats.load_data(AFM / name)]
    np.testing.assert_allclose(df["position_x_m"], [m["position x"] for m in meta], rtol=1e-12)
    np.testing.assert_allclose(df["position_y_m"], [m["position y"] for m in meta], rtol=1e-12)


# -- a generated 2,000-curve map, through BatchResult.report ------------------------
@pytest.fixture(scope="module")
def synthetic_run(tmp_path_factory):
    pytest.importorskip("plotly")
    from mapdata import synthetic_map

    from piezocantilever.io import Outputs
    batch = synthetic_map()
    out = tmp_path_factory.mktemp("synthetic")
    outs = Outputs()
    folder = outs.folder(out / "run", flag="--out")
    with outs.transaction() as tx:
        tx.write_csv(folder / "curves.csv", batch.columns(), batch.column_units())
    report = batch.report(out / "report.html")
    return report, pd.read_csv(folder / "curves.csv"), batch


def test_synthetic_2000_curve_map_in_the_browser(browser, synthetic_run):
    report, df, batch = synthetic_run
    assert len(df) == 2000
    self_contained(report)
    load(browser, report)
    check_table_and_summary(browser, df)
    check_map(browser, df)
    ids = ids_of(df)
    failed = [i for i, s in zip(ids, df["status"]) if s.startswith("failed")]
    ok = [i for i, s in zip(ids, df["status"]) if s == "ok"]
    click(browser, f"#curve-table tr[data-curve-id='{ok[1234 % len(ok)]}']")
    check_view(browser, ok[1234 % len(ok)], df)
    click(browser, f"#map [data-curve-id='{ok[-1]}']")
    check_view(browser, ok[-1], df)
    # a failed curve keeps its position: its cell shows the reason
    click(browser, f"#map [data-curve-id='{failed[3]}']")
    text = check_view(browser, failed[3], df)
    assert "no contact" in text
    check_histogram(browser, df)
    assert console_errors(browser) == []


def test_the_fitted_modulus_is_the_synthetic_curves_own(synthetic_run):
    # the closed-form curves' E = E* (1 - nu^2) comes back (the report shows the fit)
    from mapdata import NU
    _, df, _ = synthetic_run
    E = np.sort(np.unique(df["youngs_modulus_pa"].dropna().round(6)))
    true = np.geomspace(0.5e3, 20e3, 9) * (1 - NU ** 2)
    np.testing.assert_allclose(E, true, rtol=0.02)


def test_sorting_filtering_and_quantities(browser, synthetic_run):
    report, df, _ = synthetic_run
    load(browser, report)
    click(browser, "#curve-table th:nth-child(3)")  # the modulus, ascending
    v = [float(r["cells"][2][0]) if r["cells"][2][0] else math.nan
         for r in table_rows(browser)]
    n = int(np.isfinite(v).sum())
    assert v[:n] == sorted(df["youngs_modulus_pa"].dropna())
    assert all(math.isnan(x) for x in v[n:])
    click(browser, "#curve-table th:nth-child(5)")  # quality score
    click(browser, "#curve-table th:nth-child(5)")  # descending
    q = [float(r["cells"][4][0]) for r in table_rows(browser)]
    assert q == sorted(df["quality_score"], reverse=True)
    from selenium.webdriver.support.ui import Select
    Select(browser.find_element("id", "filter-status")).select_by_value("failed")
    shown = [r for r in table_rows(browser) if not r["hidden"]]
    assert len(shown) == df["status"].str.startswith("failed").sum()
    assert all(r["status"] == "failed" for r in shown)
    Select(browser.find_element("id", "filter-status")).select_by_value("")
    Select(browser.find_element("id", "filter-flag")).select_by_value("deep_indentation")
    shown = [r for r in table_rows(browser) if not r["hidden"]]
    assert len(shown) == df["flags"].str.contains("deep_indentation").sum()
    for key in ("contact_point", "quality_score", "youngs_modulus"):
        Select(browser.find_element("id", "quantity")).select_by_value(key)
        title = browser.execute_script("return document.getElementById('map-plot').data[0]"
                                       ".colorbar.title.text;")
        assert {"contact_point": "contact point", "quality_score": "quality score",
                "youngs_modulus": "Young's modulus"}[key] in title
    # the cells are still there and clickable after the map was redrawn
    click(browser, f"#map [data-curve-id='{ids_of(df)[0]}']")
    check_view(browser, ids_of(df)[0], df)
    assert console_errors(browser) == []


def check_histogram(browser, df):
    """The histogram's median and IQR are those of the accepted curves of curves.csv."""
    title = browser.execute_script("return document.getElementById('histogram')"
                                   ".layout.title.text;")
    ok = df.loc[~df["status"].str.startswith("failed"), "youngs_modulus_pa"]
    q1, med, q3 = np.percentile(ok, [25, 50, 75])
    m = re.search(r"(\d+) accepted curves: median ([0-9.e+-]+) (\S+), IQR ([0-9.e+-]+) to "
                  r"([0-9.e+-]+) (\S+)", title)
    assert int(m.group(1)) == len(ok)
    unit = m.group(3)
    for got, want in ((m.group(2), med), (m.group(4), q1), (m.group(5), q3)):
        assert UREG.Quantity(float(got), unit).to("Pa").magnitude == pytest.approx(want,
                                                                                   rel=1e-3)


# -- a folder of CSV records, each with its position in two constant columns -----------
def test_csv_records_with_position_columns(browser, tmp_path):
    from mapdata import K, hertz_record

    from piezocantilever.cli.main import main
    data = tmp_path / "data"
    data.mkdir()
    where = {}
    for i in range(6):  # a 3 x 2 grid; curve 4 never reaches the surface
        a, f = hertz_record(3e3 * (1 + 0.3 * i), seed=i, contact=(i != 4))
        x, y = (i % 3) * 2e-6, (i // 3) * 2e-6
        where[f"c{i}.csv:0"] = (x, y)
        pd.DataFrame({"force": f, "base_position": a, "position_x_m": x,
                      "position_y_m": y}).to_csv(data / f"c{i}.csv", index=False)
    report = tmp_path / "report.html"
    assert main(["characterize", "--data", str(data), "--model", "hertz", "--tip-radius",
                 "5e-6", "--poisson", "0.5", "--spring-constant", str(K), "--workers", "1",
                 "--out", str(tmp_path / "run"), "--report", str(report), "--json"]) == 0
    df = pd.read_csv(tmp_path / "run" / "curves.csv")
    for cid, x, y in zip(ids_of(df), df["position_x_m"], df["position_y_m"]):
        assert (x, y) == pytest.approx(where[cid], abs=1e-15)
    load(browser, report)
    check_table_and_summary(browser, df)
    check_map(browser, df)  # the failed curve keeps its position and its cell
    click(browser, "#map [data-curve-id='c4.csv:0']")
    assert "no contact" in check_view(browser, "c4.csv:0", df)
    click(browser, "#curve-table tr[data-curve-id='c5.csv:0']")
    check_view(browser, "c5.csv:0", df)
    assert console_errors(browser) == []


# -- without the report extra, and bad input ----------------------------------------
SPOT = str(AFM / "fmt-jpk-fd_spot3-0192.jpk-force")


def test_report_refused_up_front_without_the_extra(tmp_path, monkeypatch, capsys):
    from piezocantilever.cli.main import main
    monkeypatch.setitem(sys.modules, "plotly", None)
    status = main(["characterize", "--data", SPOT, "--tip-radius", "10e-6",
                   "--out", str(tmp_path / "run"), "--report", str(tmp_path / "r.html")])
    assert status == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "piezocantilever[report]" in lines[0], lines
    assert not (tmp_path / "run").exists() and not (tmp_path / "r.html").exists()


def test_batch_report_names_the_extra(monkeypatch, tmp_path):
    from mapdata import templates

    from piezocantilever.characterization import BatchResult, FitOptions
    from piezocantilever.errors import MissingDependencyError
    opts = FitOptions(model="hertz", tip_radius=5e-6)
    batch = BatchResult(curves=templates(opts)[:2], options=opts)
    monkeypatch.setitem(sys.modules, "plotly", None)
    with pytest.raises(MissingDependencyError, match=r"piezocantilever\[report\]"):
        batch.report(tmp_path / "r.html")
    assert not (tmp_path / "r.html").exists()


@pytest.mark.parametrize("argv, match", [
    (["--data", SPOT, "--report", "r.txt"], "must end in .html"),
    (["--sample", "spring:5", "--report", "r.html"], "--report needs --data"),
])
def test_report_flag_refuses_bad_input(tmp_path, capsys, argv, match):
    from piezocantilever.cli.main import main
    args = ["characterize", "--preset", "prc400", "--tip-radius", "10e-6",
            "--out", str(tmp_path / "o"),
            *[str(tmp_path / a) if a.startswith("r.") else a for a in argv]]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "o").exists()
