"""`mrc report`: the HTML reports of one condition and of a sweep (pipelines/report.py)."""

import html
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import polars as pl
import pytest

from mrc_core import cruise_points
from pipelines import report

SMALL_SPEC = """
aircraft = "reference"
description = "report test fixture"
[axes]
altitude_ft = [29000, 33000, 37000]
weight_lb = [350000, 400000]
sweep_deg = [30, 35]
engine = ["hbpr", "uhbpr"]
fuel_law = ["c", "d"]
wave_drag = [true, false]
cost_index = [0, 50, 100]
"""


def mrc(*args):
    return subprocess.run(
        [sys.executable, "-m", "mrc_core.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
    )


def make_sweep(folder: Path) -> Path:
    """A 96-point dataset written by the real `mrc sweep`."""
    spec = folder / "small.toml"
    spec.write_text(SMALL_SPEC)
    out = folder / "sweep"
    done = mrc("sweep", spec, "--out", out, "--quiet")
    assert done.returncode == 0, done.stderr
    return out


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    return make_sweep(tmp_path_factory.mktemp("sweep"))


def cells(page: str, table_id: str) -> dict[str, dict[str, str]]:
    """{row key: {field: data-value}} of one table of a report."""
    body = page.split(f'id="{table_id}"', 1)[1].split("</table>", 1)[0]
    rows = {}
    for key, row in re.findall(r'<tr data-point="([^"]*)"[^>]*>(.*?)</tr>', body):
        values = re.findall(r'<td data-field="([^"]*)" data-value="([^"]*)"', row)
        rows[html.unescape(key)] = dict(values)
    return rows


def test_point_report_tables_match_cruise_points(tmp_path):
    out = tmp_path / "point.html"
    done = mrc("report", "--point", "--weight-lb", 350000, "--fuel-law", "c", "--out", out)
    assert done.returncode == 0, done.stderr
    page = out.read_text()
    expected = cruise_points(weight_lb=350000, fuel_law="c", cost_index=50).point()
    rows = cells(page, "points")
    assert float(rows["mrc"]["mach"]) == pytest.approx(expected["mrc"]["mach"], rel=1e-12)
    assert float(rows["econ_50"]["mach"]) == pytest.approx(expected["econ"]["mach"], rel=1e-12)
    assert float(rows["lrc"]["range_nm"]) == pytest.approx(expected["lrc"]["range_nm"], rel=1e-12)
    assert page.count("<svg") >= 5
    inputs = dict(re.findall(r"<td data-field='([^']*)'>([^<]*)</td>", page))
    assert inputs["weight_lb"] == "350,000" and inputs["cost_index"] == "0, 50, 100"
    assert inputs["wave_drag"] == "yes" and inputs["engine"] == "default"
    assert "<script" not in page and "http://" not in page.replace("http://www.w3.org", "")


def test_point_report_takes_engines_operating_and_rating(tmp_path):
    """`--engines-operating` and `--rating` reach the report (the first was once dropped)."""
    out = tmp_path / "oei.html"
    args = ("--altitude-ft", 20000, "--engines-operating", 1, "--rating", "toga")
    done = mrc("report", "--point", *args, "--out", out)
    assert done.returncode == 0, done.stderr
    page = out.read_text()
    expected = cruise_points(altitude_ft=20000, engines_operating=1, rating="toga").point()
    all_engines = cruise_points(altitude_ft=20000).point()
    assert expected["max_level"]["converged"]
    shown = float(cells(page, "points")["max_level"]["mach"])
    assert shown == pytest.approx(expected["max_level"]["mach"], rel=1e-12)
    assert shown != pytest.approx(all_engines["max_level"]["mach"], rel=1e-3)
    assert "×1 (engine out) TOGA" in page


def test_point_report_bad_input_is_one_error_line(tmp_path):
    done = mrc("report", "--point", "--weight-lb", -3, "--out", tmp_path / "x.html")
    assert done.returncode == 2
    assert done.stderr.startswith("error: ") and "weight_lb" in done.stderr
    done = mrc("report", "--out", tmp_path / "x.html")
    assert done.returncode == 2 and "nothing to report: give a sweep DIR or --point" in done.stderr


def test_point_report_honours_cost_index_unit(tmp_path):
    """`--cost-index-unit airbus` reaches the ECON solve (it was once dropped, so the report
    showed Boeing's M_ECON) and is named wherever a cost index is shown."""
    out = tmp_path / "airbus.html"
    args = ("--cost-index", 50, "--cost-index-unit", "airbus")
    done = mrc("report", "--point", *args, "--out", out)
    assert done.returncode == 0, done.stderr
    page = out.read_text()
    airbus = cruise_points(cost_index=50, cost_index_unit="airbus").point()["econ"]
    boeing = cruise_points(cost_index=50).point()["econ"]
    shown = float(cells(page, "points")["econ_50"]["mach"])
    assert shown == pytest.approx(airbus["mach"], rel=1e-12)
    assert shown != pytest.approx(boeing["mach"], rel=1e-3)
    assert "CI 50 (Airbus kg/min)" in page and "ECON (Airbus kg/min)" in page
    assert "cost index (Airbus kg/min)" in page  # the M_ECON chart's axis
    # the API: the view's ECON-vs-CI curve is in the same unit
    view = report.compute_view({"cost_index": [100.0], "cost_index_unit": "airbus"})
    assert view.inputs["cost_index_unit"] == "airbus"
    curve = view.econ_curve.filter(
        (pl.col("model") == "with wave drag") & (pl.col("cost_index") == 100.0)
    )
    expected = cruise_points(cost_index=100, cost_index_unit="airbus").point()["econ"]["mach"]
    assert curve["mach"][0] == pytest.approx(expected, rel=1e-12)
    assert report.compute_view({}).inputs["cost_index_unit"] == "boeing"
    with pytest.raises(ValueError, match="cost_index_unit = 'kg' is not one of: boeing, airbus"):
        report.compute_view({"cost_index_unit": "kg"})


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--point", "--mach", "0.8"], "--mach is not part of the point report; use mrc point"),
        (
            ["--point", "--cost-indices", "0,50", "--cost-index", "50"],
            "give either --cost-index (50) or --cost-indices ('0,50'), not both",
        ),
        (["DIR", "--altitude-ft", "20000"], "--altitude-ft 20000 is a point option, not used"),
        (
            ["DIR", "--cost-index-unit", "airbus", "--no-wave-drag", "--cost-indices", "0"],
            "--no-wave-drag, --cost-index-unit airbus, --cost-indices 0 are point options",
        ),
        ([], "nothing to report: give a sweep DIR or --point"),
        (["DIR", "--point"], "give either a sweep DIR or --point, not both"),
        (["DIR", "--out", "FOLDER"], "--out = 'FOLDER' is a directory; give the path of an .html"),
        (["--point", "--out", "FOLDER"], "--out = 'FOLDER' is a directory"),
    ],
)
def test_report_refuses_what_it_would_ignore(sweep_dir, tmp_path, capsys, args, message):
    """An option the report would not use, or a choice it cannot make, is one error line
    (exit status 2) naming it, never silently ignored; --out a directory is not a traceback."""
    from mrc_core.cli import main

    folder = tmp_path / "folder"
    folder.mkdir()
    names = {"DIR": str(sweep_dir), "FOLDER": str(folder)}
    argv = ["report", *(names.get(a, a) for a in args)]
    if "--out" not in argv:
        argv += ["--out", str(tmp_path / "x.html")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert message.replace("FOLDER", str(folder)) in err
    assert not (tmp_path / "x.html").exists() and not any(folder.iterdir())
    with pytest.raises(ValueError, match="is a directory"):
        report.write_point_report({}, folder)


def test_sweep_report_best_designs_equal_dataset(sweep_dir, tmp_path):
    out = tmp_path / "sweep.html"
    done = mrc("report", sweep_dir, "--out", out)
    assert done.returncode == 0, done.stderr
    page = out.read_text()
    data = pl.read_parquet(sweep_dir / "points" / "**" / "*.parquet", hive_partitioning=True)
    best = cells(page, "best")
    assert len(best) == 15
    top = data.sort(["mrc_range_nm", "point_id"], descending=[True, False]).head(15)
    assert [int(k) for k in best] == top["point_id"].to_list()
    for row in top.iter_rows(named=True):
        shown = best[str(row["point_id"])]
        for field in ("mrc_mach", "mrc_range_nm", "lrc_mach", "altitude_ft", "weight_lb"):
            assert float(shown[field]) == row[field]
    counts = re.search(r"data-not-converged='(\d+)' data-thrust-limited='(\d+)'", page)
    bad = data.filter(
        ~pl.col("mrc_converged") | ~pl.col("lrc_converged") | ~pl.col("max_level_converged")
    )
    assert int(counts.group(1)) == bad.height
    assert page.count("<svg") >= 6
    econ = cells(page, "econ")
    assert set(econ) == {"CI 0", "CI 50", "CI 100"}
    best_econ = pl.read_parquet(sweep_dir / "econ" / "**" / "*.parquet", hive_partitioning=True)
    best_econ = best_econ.filter(pl.col("point_id") == top["point_id"][0]).sort("cost_index")
    assert [float(econ[f"CI {c:g}"]["mach"]) for c in best_econ["cost_index"]] == pytest.approx(
        best_econ["econ_mach"].fill_null(float("nan")).to_list(), rel=1e-12, nan_ok=True
    )
    econ_table = page.split('id="econ"', 1)[1].split("</table>", 1)[0]
    assert "<th>status</th>" in econ_table  # why a row has no numbers
    assert "id='incomplete'" not in page  # a complete sweep says nothing about it


def test_sweep_report_numbers_are_fixed_point_with_units(sweep_dir):
    """Every number in the sweep report's tables in a fixed-point format (no `4e+05`, no
    `1.074e+04` beside `9,147`), the units in the headers, CI labels without `.0`."""
    page = report.sweep_report_html(sweep_dir)
    texts = re.findall(r'<td data-field="([^"]*)" data-value="[^"]*">([^<]*)</td>', page)
    assert texts
    assert not [t for t in texts if re.search(r"\de[+-]\d", t[1])]
    thousands = re.compile(r"^\d{1,3}(,\d{3})*$")
    for field, text in texts:
        if field in ("altitude_ft", "weight_lb", "max_mrc_range_nm", "mrc_range_nm"):
            assert thousands.match(text), (field, text)
    diag = page.split('id="not-converged"', 1)[1].split("</table>", 1)[0]
    assert re.search(r'data-field="altitude_ft" data-value="37000.0">37,000<', diag)
    assert "<th>MRC SAR nm/1000 lb</th>" in page
    assert "<thead><tr><th>axis</th><th>values</th>" in page
    assert "29,000; 33,000; 37,000" in page
    svg_labels = re.findall(r"<text[^>]*>([^<]*)</text>", page)
    assert "350,000" in svg_labels and "350000" not in svg_labels  # chart axes too
    assert not [label for label in svg_labels if re.search(r"\de[+-]\d", label)]  # no 2.4e+4


def test_sweep_report_of_an_incomplete_sweep(sweep_dir, tmp_path):
    """A sweep still running or killed (manifest status not complete, chunks missing) is
    reported as such at the top, with the design points read of the study's total."""
    partial = tmp_path / "partial"
    shutil.copytree(sweep_dir, partial)
    manifest = json.loads((partial / "manifest.json").read_text())
    manifest["status"] = "running"
    (partial / "manifest.json").write_text(json.dumps(manifest))
    first = manifest["chunks"][0]
    (partial / first["path"]).unlink()
    (partial / first["path"].replace("points/", "econ/", 1)).unlink(missing_ok=True)
    out = tmp_path / "partial.html"
    done = mrc("report", partial, "--out", out)
    assert done.returncode == 0, done.stderr
    page = out.read_text()
    left = 96 - first["rows"]
    warning = page.split("<h1>Cruise sweep report</h1>", 1)[1].split("</p>", 1)[0]
    assert "id='incomplete'" in warning and "Sweep not complete" in warning
    assert f"{left:,} of 96 design points" in warning
    browser = subprocess.run(
        [sys.executable, "notebooks/sweeps.py", "--dataset", str(partial)],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=Path(__file__).resolve().parent.parent,
    )
    assert browser.returncode == 0, browser.stderr
    assert f"{left:,} design points (sweep not complete" in browser.stdout.splitlines()[0]


def make_subset_sweep(folder: Path, columns: list[str]) -> Path:
    """A 16-point dataset keeping only `columns` (written in-process)."""
    from pipelines.sweep import run_sweep

    spec = folder / "subset.toml"
    spec.write_text(
        f"columns = {json.dumps(columns)}\n[axes]\naltitude_ft = [31000, 35000]\n"
        "weight_lb = [350000, 400000]\nsweep_deg = [30, 35]\nwave_drag = [true, false]\n"
        "cost_index = [0, 50]\n"
    )
    out = folder / "subset"
    run_sweep(spec, out, backend="numpy")
    return out


@pytest.mark.parametrize(
    ("columns", "notes", "tables", "charts"),
    [  # charts: the heat map needs the range; a variation plot per swept axis needs either
        (["mrc_mach"], ["No ranking", "No solver diagnostics"], {"summary"}, 3),
        (["econ_mach"], ["No ranking", "No charts", "No solver diagnostics"], {"summary"}, 0),
        (
            ["mrc_mach", "mrc_range_nm", "lrc_mach", "econ_mach"],
            ["No solver diagnostics"],
            {"summary", "best", "econ"},
            4,
        ),
    ],
)
def test_sweep_report_of_a_column_subset(tmp_path, columns, notes, tables, charts):
    """A dataset whose spec kept a few columns gets a report of what it has, saying what the
    spec left out, not a traceback."""
    out = make_subset_sweep(tmp_path, columns)
    page_path = tmp_path / "subset.html"
    done = mrc("report", out, "--out", page_path)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    page = page_path.read_text()
    for note in notes:
        assert f"{note} (the spec's <code>columns</code> left out" in page
    shown = {name for name in ("summary", "best", "econ") if f'id="{name}"' in page}
    assert shown == tables
    if "best" in tables:
        data = pl.read_parquet(out / "points" / "**" / "*.parquet", hive_partitioning=True)
        top = data.sort(["mrc_range_nm", "point_id"], descending=[True, False]).head(15)
        assert [int(k) for k in cells(page, "best")] == top["point_id"].to_list()
    assert page.count("<svg") == charts


def test_open_dataset_validates_and_filters_lazily(sweep_dir):
    ds = report.open_dataset(sweep_dir)
    assert isinstance(ds.points, pl.LazyFrame)
    assert ds.axis_values("altitude_ft") == [29000.0, 33000.0, 37000.0]
    sub = report.filter_frame(ds.points, {"engine": ["hbpr"], "fuel_law": ["d"]}).collect()
    assert sub.height == 24 and set(sub["engine"]) == {"hbpr"}
    with pytest.raises(ValueError, match="not a sweep dataset"):
        report.open_dataset(sweep_dir / "points" / "nothing")


def test_open_dataset_rejects_a_bad_schema(sweep_dir, tmp_path):
    bad = tmp_path / "bad"
    part = bad / "points" / "engine=hbpr" / "fuel_law=d"
    part.mkdir(parents=True)
    pl.DataFrame({"point_id": [1], "mrc_mach": ["fast"]}).write_parquet(part / "p.parquet")
    with pytest.raises(ValueError, match="schema"):
        report.open_dataset(bad)


@pytest.mark.parametrize(
    ("inputs", "status"),
    [
        ({"altitude_ft": 41000.0, "weight_lb": 500000.0}, "no level flight"),
        ({"wave_drag": False}, "beyond M 0.999"),
    ],
)
def test_view_says_why_there_is_no_max_level(inputs, status):
    """The explorer's status for a missing max level: thrust below the drag already at M_MD
    (above the ceiling), or thrust still above it at M 0.999."""
    view = report.compute_view(inputs)
    rows = {row["point_id"]: row for row in view.table.iter_rows(named=True)}
    assert not rows["max_level"]["converged"]
    assert (rows["md"]["thrust_margin_lb"] < 0) == (status == "no level flight")
    _, body = report.table_rows(view.table, report.POINT_COLUMNS)
    assert [r[-1] for r in body if r[0] == "max level"] == [status]


def test_view_engine_out_and_rating():
    """The explorer's engines-operating and rating controls: one engine's MCT gives a slower
    max level than two engines', TOGA a faster one than MCT; MRC does not depend on either."""
    at = {"altitude_ft": 20000.0}
    rows = {
        (n, rating): report.compute_view(at | {"engines_operating": n, "rating": rating})
        .table.filter(pl.col("point_id").is_in(["mrc", "max_level"]))
        .rows_by_key("point_id", named=True)
        for n, rating in ((2, "mct"), (1, "mct"), (1, "toga"))
    }
    max_level = {k: v["max_level"][0] for k, v in rows.items()}
    assert all(point["converged"] for point in max_level.values())
    assert max_level[1, "mct"]["mach"] < max_level[1, "toga"]["mach"] < max_level[2, "mct"]["mach"]
    expected = cruise_points(altitude_ft=20000.0, engines_operating=1).point()["max_level"]
    assert max_level[1, "mct"]["mach"] == pytest.approx(expected["mach"], rel=1e-12)
    assert len({v["mrc"][0]["mach"] for v in rows.values()}) == 1
    margin = {k: v["mrc"][0]["thrust_margin_lb"] for k, v in rows.items()}
    assert margin[1, "mct"] < margin[2, "mct"]
    view = report.compute_view(at | {"engines_operating": 1})
    assert "×1 (engine out) MCT" in view.description
    with pytest.raises(ValueError, match=r"engines_operating = 3 is outside .*\[1, 2\]"):
        report.compute_view({"engines_operating": 3})
    with pytest.raises(ValueError, match="rating = 'max'"):
        report.compute_view({"rating": "max"})


def test_view_tables_and_formatting():
    view = report.compute_view({"weight_lb": 380000.0, "cost_index": "0, 80"})
    expected = cruise_points(weight_lb=380000.0, cost_index=80).point()
    row = view.table.filter(pl.col("point_id") == "econ_80").row(0, named=True)
    assert row["mach"] == pytest.approx(expected["econ"]["mach"], rel=1e-12)
    law_d = view.fuel_laws.filter(pl.col("point_id") == "law_d").row(0, named=True)
    assert law_d["mach_with"] == pytest.approx(expected["mrc"]["mach"], rel=1e-12)
    # non-converged values show as "—", never as numbers
    top = view.delta.filter(pl.col("point_id") == "max_level").row(0, named=True)
    assert math.isnan(top["mach_without"])
    text = report.text_table(view.delta, report.DELTA_COLUMNS)
    assert "—" in text and "nan" not in text.lower()
    assert report.format_value(-1e-9, "{:,.0f}") == "0"
    specs = report.cruise_specs(view)
    assert set(specs) == {"sar", "range", "drag", "thrust", "econ"}
    json.dumps(specs, allow_nan=False)  # strict JSON: NaN became null
    with pytest.raises(ValueError, match="cost_index"):
        report.compute_view({"cost_index": "0, fast"})
    with pytest.raises(ValueError, match="weight_lb"):
        report.compute_view({"weight_lb": -1.0})
    assert np.isfinite(view.elapsed_ms)


def test_view_curve_leaves_out_machs_below_the_polar():
    """At FL450, 600,000 lb and 1,000 ft² the slow end of the Mach grid has C_L > 10, where the
    Korn M_DD (eq 12) is negative: the curve has no numbers there (they were drawn before)."""
    view = report.compute_view(
        {"altitude_ft": 45000.0, "weight_lb": 600000.0, "wing_area_ft2": 1000.0}
    )
    curve = view.curve.with_columns(pl.col(pl.Float64).fill_nan(None))
    slow = curve.filter(pl.col("mach") < 0.8)
    assert slow.height > 0 and slow["cd"].null_count() == slow.height
    assert (curve["mach_dd"].drop_nulls() > 0).all() and curve["cd"].drop_nulls().len() > 0
    json.dumps(report.cruise_specs(view), allow_nan=False)


def test_bpr_variation_frees_the_engine(sweep_dir):
    """The BPR chart (Figure 13) varies the engine: pinning `engine` kept one BPR only."""
    ds = report.open_dataset(sweep_dir)
    fixed = report.pinned_values(ds, ("bpr", "wave_drag"))
    assert "engine" not in fixed and "bpr" not in fixed and "altitude_ft" in fixed
    sub = report.filter_frame(ds.points, {k: [v] for k, v in fixed.items()})
    assert sorted(sub.select("bpr").unique().collect()["bpr"]) == [4.9, 10.0]
    assert "bpr" not in report.pinned_values(ds, ("engine",))


def test_chart_titles_name_the_rating_and_click_only_where_it_works():
    toga = report.cruise_specs(report.compute_view({"rating": "toga"}))
    assert toga["thrust"]["title"].startswith("Thrust available (TOGA) and drag")
    assert "thrust available (TOGA)" in json.dumps(toga["thrust"])
    assert "click" not in toga["sar"]["title"]  # `mrc report` is a static file
    explorer = report.explorer_spec(report.compute_view({}))
    titles = [chart["title"] for chart in explorer["vconcat"][0]["hconcat"]]
    assert all(title.endswith("(click a point)") for title in titles)
    assert "(MCT)" in explorer["vconcat"][1]["hconcat"][1]["title"]
