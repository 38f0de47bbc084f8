"""The marimo notebooks: importable logic, script mode, and `marimo check`."""

import functools
import json
import subprocess
import sys
from pathlib import Path

import pytest

from mrc_core import cruise_points

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
sys.path.insert(0, str(NOTEBOOKS))

import explorer  # noqa: E402
import sweeps  # noqa: E402


def test_marimo_check_is_clean():
    done = subprocess.run(
        [sys.executable, "-m", "marimo", "check", str(NOTEBOOKS)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "warning" not in (done.stdout + done.stderr).lower()


def test_cli_inputs_parse_and_reject():
    inputs = explorer.cli_inputs(
        {"altitude-ft": "35000", "fuel-law": "c", "no-wave-drag": "", "cost-index": "0,80"}
    )
    assert inputs["altitude_ft"] == 35000.0 and inputs["fuel_law"] == "c"
    assert inputs["wave_drag"] is False and inputs["cost_index"] == (0.0, 80.0)
    with pytest.raises(ValueError, match="unknown option --bogus"):
        explorer.cli_inputs({"bogus": "1"})
    with pytest.raises(ValueError, match="not a number"):
        explorer.cli_inputs({"weight-lb": "heavy"})
    # outside a control's range: refused with the range, never clamped (nor a widget traceback)
    with pytest.raises(ValueError, match=r"--weight-lb = -5 is outside .* \[100000, 600000\] lb"):
        explorer.cli_inputs({"weight-lb": "-5"})
    with pytest.raises(ValueError, match=r"--altitude-ft = 60000 is outside .* \[5000, 45000\] ft"):
        explorer.cli_inputs({"altitude-ft": "60000"})
    with pytest.raises(ValueError, match="--sweep-deg = nan is outside"):
        explorer.cli_inputs({"sweep-deg": "nan"})
    with pytest.raises(ValueError, match="--weight-lb needs a value"):
        explorer.cli_inputs({"weight-lb": ""})
    # marimo splits `--isa-dev-c -10` into {"isa-dev-c": "", "10": ""}
    assert explorer.cli_inputs({"isa-dev-c": "", "10": "", "weight-lb": 3.8e5})["isa_dev_c"] == -10
    engine_out = explorer.cli_inputs({"engines-operating": 1, "rating": "TOGA"})
    assert engine_out["engines_operating"] == 1 and engine_out["rating"] == "toga"
    with pytest.raises(ValueError, match=r"--fuel-law = 'z' is not one of: a, b, c, d"):
        explorer.cli_inputs({"fuel-law": "z"})  # the app showed law (d) without a word
    with pytest.raises(ValueError, match=r"--rating = 'xyz' is not one of: mct, toga"):
        explorer.cli_inputs({"rating": "xyz"})
    assert explorer.cli_inputs({"aircraft": "/tmp/My.toml"})["aircraft"] == "/tmp/My.toml"
    with pytest.raises(ValueError, match="--engines-operating = 1.5 is not a whole number"):
        explorer.cli_inputs({"engines-operating": 1.5})


def test_status_line_reports_budget():
    assert "12.3 ms" in explorer.status_line(12.34) and "✓" in explorer.status_line(12.3)
    assert "⚠" in explorer.status_line(150.0)


def test_script_mode_prints_tables():
    done = subprocess.run(
        [
            sys.executable,
            str(NOTEBOOKS / "explorer.py"),
            "--altitude-ft",
            "35000",
            "--weight-lb",
            "380000",
            "--fuel-law",
            "c",
        ],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr
    mrc = cruise_points(altitude_ft=35000, weight_lb=380000, fuel_law="c").point()["mrc"]
    line = next(x for x in done.stdout.splitlines() if x.startswith("MRC "))
    assert f"{mrc['mach']:.4f}" in line and f"{mrc['range_nm']:,.0f}" in line
    assert "With / without wave drag" in done.stdout and "Table 4" in done.stdout
    for bad_args in (["--weight-lb", "heavy"], ["--weight-lb=-5"]):
        bad = subprocess.run(
            [sys.executable, str(NOTEBOOKS / "explorer.py"), *bad_args],
            capture_output=True,
            text=True,
            timeout=180,
            cwd=ROOT,
        )
        assert bad.returncode == 2 and bad.stderr.startswith("error: "), bad.stderr
        assert "Traceback" not in bad.stderr
    help_ = subprocess.run(
        [sys.executable, str(NOTEBOOKS / "explorer.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=ROOT,
    )
    assert help_.returncode == 0 and help_.stdout.startswith("usage: "), help_.stderr
    assert (
        "--engines-operating" in help_.stdout and "--weight-lb [100000, 600000] lb" in help_.stdout
    )


def test_update_budget_after_warm_up():
    from pipelines import report

    report.warm_up()
    best = min(_update_ms(report, w) for w in (350e3, 360e3, 370e3, 380e3))
    assert best < 100.0, f"an update took {best:.0f} ms"


def _update_ms(report, weight):
    """What the explorer's update cell does: solve, tables, the charts' element."""
    import time

    start = time.perf_counter()
    view = report.compute_view({"weight_lb": weight})
    explorer.cruise_tables(view)
    chart = explorer.vega_chart(report.explorer_spec(view))
    assert len(chart.text) > 10_000
    return (time.perf_counter() - start) * 1000.0


def test_explorer_spec_shares_one_curve():
    from pipelines import report

    view = report.compute_view({"cost_index": "0, 80"})
    spec = report.explorer_spec(view)
    json.dumps(spec, allow_nan=False)
    assert set(spec["datasets"]) == set(report.DATASETS)
    rows = spec["datasets"]["curve"]  # one row per wave-drag model, 200 Mach values each
    assert [r["model"] for r in rows] == report.MODEL_DOMAIN
    assert all(len(r["mach"]) == len(report.MACH_GRID) for r in rows)
    assert spec["params"][0]["views"] == ["sar_points", "range_points"]
    assert {m["point_id"] for m in spec["datasets"]["markers"]} <= set(view.table["point_id"])
    assert len(spec["vconcat"]) == 3


def test_selection_css_marks_the_picked_rows():
    css = explorer.selection_css(["lrc", "econ_80"])
    assert 'table#points tr[data-point="lrc"]' in css and "wave-delta" in css
    assert css.endswith("{background:#fff3bf}")
    assert explorer.selection_css([]) == ""


def test_vega_chart_selection_value():
    from pipelines import report

    view = report.compute_view({})
    chart = explorer.vega_chart(report.sar_spec(view))
    assert chart.value == []
    assert chart._convert_value({"pick": {"point_id": ["lrc"]}}) == ["lrc"]


def test_sweep_browser_on_a_column_subset(tmp_path):
    """What a dataset without the range and drag columns lacks is None, not an error."""
    from test_report import make_subset_sweep

    folder = make_subset_sweep(tmp_path, ["mrc_mach", "lrc_mach"])
    shown = sweeps.browse(folder, {}, "altitude_ft", "weight_lb", "mrc_mach", "sweep_deg")
    assert shown["rows"] == 16
    assert shown["best"] is None and shown["drag"] is None
    assert shown["heatmap"].to_dict()["mark"]["type"] == "rect"
    assert shown["variation"] is not None
    assert shown["summary"]["points"].sum() == 16
    nothing = sweeps.browse(folder, {}, "altitude_ft", "weight_lb", None, "sweep_deg")
    assert nothing["heatmap"] is None
    same_axis = sweeps.browse(folder, {}, "altitude_ft", "altitude_ft", "mrc_mach", "sweep_deg")
    assert same_axis["heatmap"] is None and same_axis["variation"] is not None  # no crash


def test_sweep_browser_logic(tmp_path):
    from test_report import make_sweep

    folder = make_sweep(tmp_path)
    shown = sweeps.browse(
        folder,
        {"engine": ["hbpr"], "fuel_law": ["d"]},
        "altitude_ft",
        "weight_lb",
        "mrc_range_nm",
        "sweep_deg",
    )
    assert shown["rows"] == 24
    assert set(shown["best"]["engine"]) == {"hbpr"}
    assert shown["heatmap"].to_dict()["mark"]["type"] == "rect"


def test_sweep_browser_script_mode_prints_the_summary(tmp_path):
    """`python notebooks/sweeps.py --dataset DIR` prints the summary (it printed nothing)."""
    from test_report import make_subset_sweep

    folder = make_subset_sweep(tmp_path, ["mrc_mach", "lrc_mach"])
    script = [sys.executable, str(NOTEBOOKS / "sweeps.py")]
    run = functools.partial(subprocess.run, capture_output=True, text=True, timeout=180, cwd=ROOT)
    done = run([*script, "--dataset", str(folder)])
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"{folder}: 16 design points")
    assert "points" in done.stdout and "wave_drag" in done.stdout  # the subset has no flags
    missing = run(script)
    assert missing.returncode == 2 and missing.stderr.startswith("error: give --dataset DIR")


def test_script_json_is_strict():
    """`--json` writes null for a missing number (NaN is not JSON), as `mrc point --json`."""
    from pipelines import report

    view = report.compute_view({"wave_drag": False})
    rows = json.loads(explorer.table_json(view), parse_constant=pytest.fail)
    max_level = next(row for row in rows if row["point_id"] == "max_level")
    assert max_level["mach"] is None and max_level["converged"] is False
