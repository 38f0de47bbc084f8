"""`mrc sweep` / `mrc summarize`: rows against `mrc point --json`, specs, DIR safety, schemas."""

import json
import math
import os
import shutil
import subprocess
import sys

import numpy as np
import polars as pl
import pytest
from test_sweep_support import REPO, SMALL_SPEC, part_files, read_table, run_cli, write_spec

from mrc_core.cruise import POINT_FIELDS, cruise_points
from pipelines import sweep as sweep_module
from pipelines.cli import main as pipeline_main
from pipelines.schemas import (
    ECON_COLUMNS,
    OUTPUT_COLUMNS,
    PARTITION_KEYS,
    econ_schema,
    one_pass_schema,
    points_schema,
)
from pipelines.spec import load_spec
from pipelines.summarize import best_designs
from pipelines.sweep import run_sweep


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    """The 96-point SMALL_SPEC on the default backend (that of `mrc point`), 4 chunks."""
    folder = tmp_path_factory.mktemp("small")
    spec = write_spec(folder)
    out = folder / "out"
    assert (
        pipeline_main(["sweep", str(spec), "--out", str(out), "--chunk-size", "16", "--quiet"]) == 0
    )
    return spec, out


def _point_json(capsys, row: dict, cost_index: float) -> dict:
    from mrc_core.cli import main as mrc_main

    argv = [
        "point", "--json",
        "--altitude-ft", repr(row["altitude_ft"]),
        "--weight-lb", repr(row["weight_lb"]),
        "--sweep-deg", repr(row["sweep_deg"]),
        "--wing-area-ft2", repr(row["wing_area_ft2"]),
        "--engine", row["engine"],
        "--fuel-law", row["fuel_law"],
        "--isa-dev-c", repr(row["isa_dev_c"]),
        "--cost-index", repr(cost_index),
    ]  # fmt: skip
    if not row["wave_drag"]:
        argv.append("--no-wave-drag")
    capsys.readouterr()
    assert mrc_main(argv) == 0
    return json.loads(capsys.readouterr().out)


def _same(sweep_value, json_value, column):
    if json_value is None or sweep_value is None:
        assert sweep_value is None and json_value is None, column
    elif isinstance(json_value, bool) or isinstance(json_value, int):
        assert sweep_value == json_value, column
    else:
        assert math.isclose(sweep_value, json_value, rel_tol=1e-12, abs_tol=1e-15), (
            column,
            sweep_value,
            json_value,
        )


def test_rows_equal_mrc_point_json(small_sweep, capsys):
    spec, out = small_sweep
    points = read_table(out)
    econ = read_table(out, "econ")
    assert points.height == 96 and econ.height == 192
    assert points["point_id"].to_list() == list(range(96))
    # one point of every (engine, fuel law, wave drag) cell, at varied altitude/weight/sweep
    rows = points.group_by(["engine", "fuel_law", "wave_drag"]).agg(pl.all().get(5)).to_dicts()
    rows += points.filter(pl.col("point_id").is_in([0, 95])).to_dicts()
    for row in rows:
        for ci in (0.0, 80.0):
            expected = _point_json(capsys, row, ci)
            for point in ("mrc", "lrc", "max_level"):
                for field in POINT_FIELDS:
                    _same(row[f"{point}_{field}"], expected[point][field], f"{point}_{field}")
            econ_row = econ.filter(
                (pl.col("point_id") == row["point_id"]) & (pl.col("cost_index") == ci)
            ).to_dicts()
            assert len(econ_row) == 1
            for field in POINT_FIELDS:
                _same(econ_row[0][f"econ_{field}"], expected["econ"][field], f"econ_{field}")


def test_rows_equal_mrc_point_subprocess(small_sweep):
    """The real `mrc point --json` command line, for one point."""
    _, out = small_sweep
    row = read_table(out).filter(pl.col("point_id") == 37).to_dicts()[0]
    args = [
        sys.executable, "-m", "mrc_core.cli", "point", "--json",
        "--altitude-ft", repr(row["altitude_ft"]), "--weight-lb", repr(row["weight_lb"]),
        "--sweep-deg", repr(row["sweep_deg"]), "--engine", row["engine"],
        "--fuel-law", row["fuel_law"], "--isa-dev-c", repr(row["isa_dev_c"]),
    ]  # fmt: skip
    if not row["wave_drag"]:
        args.append("--no-wave-drag")
    done = subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert done.returncode == 0, done.stderr
    expected = json.loads(done.stdout)
    for point in ("mrc", "lrc", "max_level"):
        for field in POINT_FIELDS:
            _same(row[f"{point}_{field}"], expected[point][field], f"{point}_{field}")


def test_layout_manifest_and_schemas(small_sweep):
    spec_path, out = small_sweep
    spec = load_spec(spec_path)
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert manifest["spec_hash"] == spec.hash
    assert manifest["rows"] == {
        "points": 96,
        "econ": 192,
        "points_written": 96,
        "econ_written": 192,
    }
    assert manifest["package"]["version"]
    assert all(c["status"] == "done" for c in manifest["chunks"])
    assert manifest["timing"]["runs"][0]["chunks_run"] == len(manifest["chunks"]) == 8
    files = part_files(out)
    assert "points/engine=hbpr/fuel_law=d/part-000000.parquet" in files
    assert "econ/engine=uhbpr/fuel_law=c/part-000007.parquet" in files
    points, econ = read_table(out), read_table(out, "econ")
    assert set(OUTPUT_COLUMNS) <= set(points.columns)
    assert set(ECON_COLUMNS) <= set(econ.columns)
    points_schema(points.columns, spec).validate(points)
    econ_schema(econ.columns, spec).validate(econ)
    # the schemas check data, not only dtypes
    bad = points.with_columns(pl.lit(1.5).alias("mrc_mach"))
    with pytest.raises(Exception, match="mrc_mach"):
        points_schema(points.columns).validate(bad)
    # a repeated (point_id, cost_index) pair fails both the spec's and the generic schema
    repeated = pl.concat([econ, econ.head(1)])
    for schema in (econ_schema(econ.columns, spec), econ_schema(econ.columns)):
        with pytest.raises(Exception, match="unique|duplicate"):
            schema.validate(repeated)
    # a repeated point_id fails, in order or not; distinct ids in any order pass
    ordered = points.sort("point_id")
    points_schema(points.columns, spec).validate(ordered)
    points_schema(points.columns, spec).validate(ordered.reverse())
    for dup in (pl.concat([ordered, ordered.tail(1)]), pl.concat([ordered.tail(1), ordered])):
        with pytest.raises(Exception, match="unique_point_id"):
            points_schema(points.columns, spec).validate(dup)
    same_ci = econ.with_columns(pl.lit(econ["cost_index"][0]).alias("cost_index"))
    with pytest.raises(Exception, match="unique_point_id_and_cost_index"):
        econ_schema(econ.columns, spec).validate(same_ci)
    # factorial order: altitude fastest, engine outermost
    first = points.head(4)
    assert first["altitude_ft"].to_list() == [25000.0, 33000.0, 41000.0, 25000.0]
    assert points.filter(pl.col("point_id") < 48)["engine"].unique().to_list() == ["hbpr"]
    # a points part read alone carries its partition keys; an econ part leaves them to the path
    points_part = next(f for f in files if f.startswith("points/"))
    econ_part = points_part.replace("points/", "econ/")
    assert {"engine", "fuel_law"} <= set(pl.read_parquet(out / points_part).columns)
    assert not {"engine", "fuel_law"} & set(pl.read_parquet(out / econ_part).columns)
    keys = econ.select("engine", "fuel_law").unique().sort("engine", "fuel_law").rows()
    assert keys == points.select("engine", "fuel_law").unique().sort("engine", "fuel_law").rows()


def test_one_pass_validation_agrees_with_the_schemas(small_sweep):
    """The sweep validates each chunk by `one_pass_schema` (one polars query) and falls back to
    the per-column schema where that fails: every corruption is caught and named by its check,
    and a valid frame the one-pass rules cannot prove (ids out of order) still passes."""
    spec_path, out = small_sweep
    spec = load_spec(spec_path)
    points = read_table(out).sort("point_id")
    econ = read_table(out, "econ").sort("point_id", "cost_index").drop(PARTITION_KEYS)
    tables = {"points": points, "econ": econ}  # an econ part as written: keys in its path
    for which, table in tables.items():
        full, fast = sweep_module._schemas(spec)[which]
        fast.validate(table)
        sweep_module._validate(spec, table, which)
    corrupt = {
        "mrc_mach": ("points", points.with_columns(pl.lit(1.5).alias("mrc_mach"))),
        "altitude_ft": ("points", points.with_columns(pl.lit(26000.0).alias("altitude_ft"))),
        "weight_lb": ("points", points.with_columns(pl.lit(-1.0).alias("weight_lb"))),
        "engine": ("points", points.with_columns(pl.lit("turbojet").alias("engine"))),
        "bpr": ("points", points.with_columns(pl.lit(None, pl.Float64).alias("bpr"))),
        "mrc_range_nm": ("points", points.with_columns(pl.lit(0.0).alias("mrc_range_nm"))),
        "unique_point_id": ("points", pl.concat([points, points.tail(1)])),
        "cost_index": ("econ", econ.with_columns(pl.lit(7.0).alias("cost_index"))),
        "econ_mach": ("econ", econ.with_columns(pl.lit(0.0).alias("econ_mach"))),
        "unique_point_id_and_cost_index": ("econ", pl.concat([econ, econ.head(1)])),
    }
    for name, (which, bad) in corrupt.items():
        full, fast = sweep_module._schemas(spec)[which]
        with pytest.raises(Exception, match="data_checks"):
            fast.validate(bad)
        with pytest.raises(RuntimeError, match=name):
            sweep_module._validate(spec, bad, which)
    with pytest.raises(ValueError, match="no rules for the frame checks"):
        one_pass_schema(econ_schema(econ.columns))  # the generic schema's unique=
    with pytest.raises(ValueError, match="no rules for the frame checks"):
        one_pass_schema(econ_schema(econ.columns, spec))  # its unique check, without econ_rules
    for which, table in tables.items():  # valid, but not in the order the one-pass rules need
        full, fast = sweep_module._schemas(spec)[which]
        with pytest.raises(Exception, match="data_checks"):
            fast.validate(table.reverse())
        sweep_module._validate(spec, table.reverse(), which)


def test_chunk_model_from_gathered_constants_is_the_per_point_model(tmp_path, monkeypatch):
    """A chunk's model is built from the ISA state and Korn constants of the spec's altitude and
    sweep values, gathered per point: bitwise the model built point by point."""
    spec = load_spec(write_spec(tmp_path))
    plan, _, _ = sweep_module.prepare(spec, tmp_path / "out", chunk_size=16)
    built = []
    real = sweep_module.build_model

    def spy(cond, *gathered):
        built.append((real(cond, *gathered), real(cond)))
        return built[-1][0]

    monkeypatch.setattr(sweep_module, "build_model", spy)
    for chunk in plan.chunks[:3]:
        sweep_module.solve_chunk(plan, chunk)
    assert len(built) == 3
    for gathered, per_point in built:
        for name in gathered.params._fields:
            a, b = getattr(gathered.params, name), getattr(per_point.params, name)
            assert np.array_equal(np.asarray(a), np.asarray(b)), name
        for name, value in vars(per_point.atmosphere).items():
            assert np.array_equal(getattr(gathered.atmosphere, name), value), name
        assert np.array_equal(gathered.tsfc_scale_per_s, per_point.tsfc_scale_per_s)
        assert np.array_equal(gathered.thrust_static_n, per_point.thrust_static_n)
        assert all(np.array_equal(a, b) for a, b in zip(gathered.korn, per_point.korn, strict=True))


def test_dask_chunks_announce_compiles_unless_quiet(tmp_path, monkeypatch):
    """On a cold numba cache each Dask worker compiles the kernels itself, for minutes the
    driver's own compile notice cannot see: the chunks it sends ask the workers to say so,
    unless the sweep is quiet."""
    import mrc_core.cli

    spec = write_spec(tmp_path)
    plan, _, _ = sweep_module.prepare(load_spec(spec), tmp_path / "chunks", chunk_size=16)
    calls = []
    monkeypatch.setattr(mrc_core.cli, "announce_compiles", lambda: calls.append("worker"))
    sweep_module.run_chunk(plan, 0)
    assert calls == []
    sweep_module.run_chunk(plan, 1, announce=True)
    assert calls == ["worker"]
    asked = []
    monkeypatch.setattr(
        sweep_module, "_execute_dask", lambda *args, announce, **kw: asked.append(announce)
    )
    for quiet in (True, False):
        run_sweep(spec, tmp_path / f"dask-{quiet}", workers=2, chunk_size=16, quiet=quiet)
    assert asked == [False, True]


def test_axis_positions_are_unravel_index():
    rng = np.random.default_rng(7)
    for _ in range(300):
        shape = tuple(int(s) for s in rng.integers(1, 7, rng.integers(1, 6)))
        total = int(np.prod(shape))
        start = int(rng.integers(0, total))
        n = int(rng.integers(1, total - start + 1))
        expected = np.unravel_index(np.arange(start, start + n), shape)
        got = sweep_module._axis_positions(start, n, shape)
        assert all(np.array_equal(e, g) for e, g in zip(expected, got, strict=True)), shape


def test_rerun_complete_is_a_no_op(small_sweep):
    spec, out = small_sweep
    before = {p: (out / p).stat().st_mtime_ns for p in part_files(out)}
    manifest = run_sweep(spec, out, quiet=True)
    assert manifest["timing"]["runs"][-1]["chunks_run"] == 0
    assert {p: (out / p).stat().st_mtime_ns for p in part_files(out)} == before


def test_summary_line_rate_keeps_slow_rates():
    """A tiny study that spent its time compiling must not print "0 points/s"."""
    assert sweep_module._rate(0.1234) == "0.123"
    assert sweep_module._rate(57.25) == "57.2"
    assert sweep_module._rate(1_234_567.8) == "1,234,568"
    assert sweep_module._rate(None) == "0"


def test_summarize_best_designs(small_sweep, capsys):
    _, out = small_sweep
    points = read_table(out).filter(pl.col("mrc_converged"))
    result = best_designs(out, by=["engine", "wave_drag"])
    assert result.height == 8
    for row in result.to_dicts():
        group = points.filter(
            (pl.col("engine") == row["engine"]) & (pl.col("wave_drag") == row["wave_drag"])
        )
        metric = "mrc_range_nm" if row["best_by"] == "range" else "mrc_sar_nm_per_1000lb"
        best = group.sort(metric, descending=True).row(0, named=True)
        assert row["point_id"] == best["point_id"]
        assert row[metric] == best[metric]
    assert pipeline_main(["summarize", str(out), "--by", "fuel_law", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {(r["fuel_law"], r["best_by"]) for r in rows} == {
        (law, by) for law in ("c", "d") for by in ("range", "sar")
    }
    overall = best_designs(out, by=[])
    assert overall["best_by"].to_list() == ["range", "sar"]
    assert overall["mrc_range_nm"][0] == points["mrc_range_nm"].max()
    assert pipeline_main(["summarize", str(out), "--by", "engin"]) == 2
    assert "did you mean 'engine'" in capsys.readouterr().err
    assert pipeline_main(["summarize", str(out), "--point", "lrc", "--feasible"]) == 0
    assert "best LRC designs" in capsys.readouterr().out
    from pipelines.summarize import _format  # whole numbers plainly; SARs to two decimals

    assert [_format(v) for v in (41000.0, 30.0, 4.9, 61.7, 0.87641)] == [
        "41,000",
        "30",
        "4.9",
        "61.70",
        "0.8764",
    ]


@pytest.mark.parametrize(
    ("by", "message"),
    [
        ("engine,engine", "--by = 'engine,engine' names 'engine' more than once"),
        ("fuel_law,engine,fuel_law", "names 'fuel_law' more than once"),
        ("mrc_mach", "--by column 'mrc_mach' is not an axis of the study; group by one or more"),
        ("point_id", "--by column 'point_id' is not an axis of the study"),
    ],
)
def test_summarize_refuses_repeated_and_non_axis_by(small_sweep, capsys, by, message):
    """Once a polars DuplicateError traceback: a repeated --by column, or an output column
    (also kept as a design column), is one error line listing the valid --by columns."""
    _, out = small_sweep
    assert pipeline_main(["summarize", str(out), "--by", by]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and message in err, err
    assert "altitude_ft, weight_lb, wing_area_ft2, sweep_deg, wave_drag, fuel_law, engine" in err
    with pytest.raises(ValueError, match="more than once"):
        best_designs(out, by=["engine", "engine"])


def test_summarize_says_an_incomplete_sweep_is_partial(small_sweep, tmp_path, capsys):
    _, out = small_sweep
    partial = tmp_path / "partial"
    shutil.copytree(out, partial)
    manifest = json.loads((partial / "manifest.json").read_text())
    manifest["status"] = "running"
    (partial / "manifest.json").write_text(json.dumps(manifest))
    (partial / manifest["chunks"][0]["path"]).unlink()
    assert pipeline_main(["summarize", str(partial), "--by", "engine"]) == 0
    title = capsys.readouterr().out.splitlines()[0]
    left = 96 - manifest["chunks"][0]["rows"]
    assert f"(sweep not complete: committed chunks only, {left:,} of 96 design points" in title


def test_columns_subset_and_defaults(tmp_path):
    spec = write_spec(
        tmp_path,
        """
columns = ["mrc_mach", "mrc_range_nm", "max_level_*", "econ_mach"]
[axes]
weight_lb = { start = 300000, stop = 400000, step = 50000 }
cost_index = [20]
""",
    )
    out = tmp_path / "out"
    run_sweep(spec, out, backend="numpy")
    points, econ = read_table(out), read_table(out, "econ")
    outputs = [c for c in points.columns if c in OUTPUT_COLUMNS]
    assert outputs == ["mrc_mach", "mrc_range_nm"] + [f"max_level_{f}" for f in POINT_FIELDS]
    assert [c for c in econ.columns if c.startswith("econ_")] == ["econ_mach"]
    # axes left out take the airplane's values
    assert points["weight_lb"].to_list() == [300000.0, 350000.0, 400000.0]
    row = points.row(0, named=True)
    assert (row["altitude_ft"], row["wing_area_ft2"], row["sweep_deg"]) == (33000.0, 3100.0, 35.0)
    assert (row["engine"], row["bpr"], row["fuel_law"], row["wave_drag"]) == (
        "hbpr",
        4.9,
        "d",
        True,
    )
    assert (row["fuel_lb"], row["reserve_fraction"], row["engines_operating"]) == (161000.0, 0.1, 2)


def test_any_axis_may_be_fixed_as_one_value(tmp_path):
    """`[fixed] cost_index = 50` (and any other axis) is the axis with that one value."""
    fixed = load_spec(
        write_spec(tmp_path, "[fixed]\ncost_index = 50\nengine = 'uhbpr'\n", "f.toml")
    )
    axes = load_spec(
        write_spec(tmp_path, "[axes]\ncost_index = [50]\nengine = ['uhbpr']\n", "a.toml")
    )
    assert fixed.cost_index == axes.cost_index == (50.0,)
    assert fixed.axes == axes.axes
    upper = "[fixed]\nrating = 'TOGA'\ncost_index_unit = 'Airbus'\n"
    shouted = load_spec(write_spec(tmp_path, upper, "u.toml"))
    assert (shouted.rating, shouted.cost_index_unit) == ("toga", "airbus")  # case ignored


def test_fixed_rating_sets_the_thrust_of_every_point(tmp_path):
    """fixed.rating = "toga" gives `mrc point --rating toga`'s numbers; left out, it is MCT,
    and the hash of a spec without the key is that of one with rating = "mct"."""
    axes = "[axes]\naltitude_ft = [31000, 37000]\nweight_lb = [350000]\n"
    toga = write_spec(tmp_path, axes + '[fixed]\nrating = "toga"\n', "toga.toml")
    out = tmp_path / "toga"
    run_sweep(toga, out, backend="numpy")
    points = read_table(out).sort("point_id")
    altitude_ft = points["altitude_ft"].to_numpy()
    toga_points = cruise_points(altitude_ft=altitude_ft, weight_lb=350000.0, rating="toga")
    mct_points = cruise_points(altitude_ft=altitude_ft, weight_lb=350000.0)
    for point in ("mrc", "max_level"):
        for field in ("mach", "thrust_available_lb", "thrust_margin_lb"):
            column = points[f"{point}_{field}"].to_numpy()
            np.testing.assert_allclose(column, toga_points[point][field], rtol=1e-9)
    assert (points["max_level_mach"].to_numpy() > mct_points["max_level"]["mach"]).all()
    thrust = points["mrc_thrust_available_lb"].to_numpy()
    assert (thrust > mct_points["mrc"]["thrust_available_lb"]).all()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec"]["resolved"]["rating"] == "toga"
    mct = load_spec(write_spec(tmp_path, axes + '[fixed]\nrating = "mct"\n', "mct.toml"))
    default = load_spec(write_spec(tmp_path, axes, "default.toml"))
    assert mct.hash == default.hash != load_spec(toga).hash


def test_bpr_axis_resolves_engines(tmp_path):
    spec = load_spec(write_spec(tmp_path, "[axes]\nbpr = [10.0, 4.9]\n"))
    assert spec.axes["engine"] == ("uhbpr", "hbpr")
    assert spec.engine_source == "bpr"


def test_example_specs_are_valid():
    sizes = {p.stem: load_spec(p).n_points for p in (REPO / "pipelines" / "specs").glob("*.toml")}
    assert {"fig05_altitude", "fig07_weight", "fig10_area", "fig11_sweep", "fig13_bpr"} <= set(
        sizes
    )
    assert max(sizes.values()) >= 10_000_000


BAD_SPECS = [
    ("altitude_ft = [30000]", ["unknown top-level key 'altitude_ft' (put it under [axes])"]),
    ("colums = ['mrc_mach']", ["unknown top-level key 'colums' (did you mean 'columns'?)"]),
    ("[axes]\naltitude = [30000]", ["unknown key axes.altitude (did you mean 'altitude_ft'?)"]),
    ("[fixed]\nisa_dev = 5", ["unknown key fixed.isa_dev (did you mean 'isa_dev_c'?)"]),
    ("[axes]\nweight_lb = []", ["axes.weight_lb is empty"]),
    (
        "[axes]\naltitude_ft = { start = 41000, stop = 25000, step = 2000 }",
        ["the range axes.altitude_ft is reversed (start = 41000 > stop = 25000)"],
    ),
    (
        "[axes]\naltitude_ft = { start = 1, stop = 2, step = 0 }",
        ["axes.altitude_ft.step = 0 must be positive"],
    ),
    (
        "[axes]\naltitude_ft = { start = 1, stop = 2, steps = 1 }",
        ["unknown key 'steps' in the range axes.altitude_ft (did you mean 'step'?)"],
    ),
    ("[axes]\naltitude_ft = [30000, 70000]", ["axes.altitude_ft: altitude_ft = 70", "valid range"]),
    ("[axes]\nsweep_deg = [35, 75]", ["axes.sweep_deg: sweep_deg = 75 deg is outside the valid"]),
    ("[axes]\nweight_lb = [100000]", ["axes.weight_lb: weight_lb = 100,000 lb", "usable fuel"]),
    ("[fixed]\nisa_dev_c = 80", ["fixed.isa_dev_c: isa_dev_c = 80 C is outside the valid range"]),
    ("[fixed]\nrating = 'max'", ["fixed.rating = 'max' is not one of: mct, toga"]),
    ("[fixed]\nengine = 5", ["fixed.engine value 5 must be a name (string)"]),
    ("[fixed]\naltitude_ft = 80000", ["fixed.altitude_ft: altitude_ft = 80,000 ft is outside"]),
    ("[fixed]\ncost_index = [0, 50]", ["fixed.cost_index must be a single value"]),
    (
        "[fixed]\nfuel_lb = 200000",
        ["fixed.fuel_lb: fuel_lb = 200,000 lb is outside the valid range (0, 161,000] lb"],
    ),
    (
        "[axes]\nengine = ['hbr']",
        ["axes.engine = 'hbr' is not an engine of airplane 'reference' (did you mean 'hbpr'?)"],
    ),
    (
        "[axes]\nbpr = [7.0]",
        ["axes.bpr = 7 matches no engine of airplane 'reference': hbpr (bpr 4.9), uhbpr (bpr 10)"],
    ),
    ("[axes]\nfuel_law = ['e']", ["axes.fuel_law = 'e' is not one of: a, b, c, d"]),
    ("[axes]\nwave_drag = ['yes']", ["axes.wave_drag value 'yes' must be true or false"]),
    ("[axes]\ncost_index = [0, 1200]", ["axes.cost_index = 1", "outside the valid range [0, 999]"]),
    ("[axes]\nweight_lb = [3e5, 3e5]", ["axes.weight_lb lists 300000 more than once"]),
    (
        "columns = ['mrc_rnage_nm']",
        ["columns entry 'mrc_rnage_nm' matches no output column (did you mean 'mrc_range_nm'?)"],
    ),
    ("[axes]\nengine = ['hbpr']\nbpr = [4.9]", ["give either axes.engine (names) or axes.bpr"]),
    ("aircraft = 'concorde'", ["aircraft: aircraft = 'concorde' is not a built-in aircraft"]),
    ("[axes\nweight_lb = 1", ["not valid TOML"]),
    ("chunk_size = 0", ["chunk_size = 0 is outside the valid range"]),
]


@pytest.mark.parametrize("text, messages", BAD_SPECS)
def test_bad_spec_is_refused_with_one_message(tmp_path, capsys, text, messages):
    spec = write_spec(tmp_path, text + "\n")
    out = tmp_path / "out"
    assert pipeline_main(["sweep", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    for message in messages:
        assert message in err
    assert not out.exists()  # validated before anything is written


def test_spec_that_is_not_utf8_names_the_file(tmp_path, capsys):
    spec = tmp_path / "latin1.toml"
    spec.write_bytes(b'description = "Fl\xfcgel"\n')
    assert pipeline_main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {spec}: not UTF-8 text") and err.count("\n") == 1, err


def test_bad_spec_through_mrc_console_script(tmp_path):
    spec = write_spec(tmp_path, "[axes]\naltitude = [30000]\n")
    done = subprocess.run(
        ["mrc", "sweep", str(spec), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 2
    assert "did you mean 'altitude_ft'" in done.stderr and "Traceback" not in done.stderr


def test_study_too_large_for_the_disk(tmp_path, capsys, monkeypatch):
    huge = write_spec(
        tmp_path,
        """
[axes]
altitude_ft = { start = 0, stop = 60000, step = 1 }
weight_lb = { start = 200000, stop = 500000, step = 1 }
cost_index = [0, 100]
""",
        "huge.toml",
    )
    assert pipeline_main(["sweep", str(huge), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "18,000,360,001 design points" in err and "pass --force" in err
    assert not (tmp_path / "out").exists()
    # a small study on a (pretend) full disk: refused, and --force runs it
    monkeypatch.setattr(sweep_module, "_free_bytes", lambda out: 10)
    small = write_spec(tmp_path, "[axes]\nweight_lb = [3e5, 4e5]\n")
    assert pipeline_main(["sweep", str(small), "--out", str(tmp_path / "s")]) == 2
    assert "only 0.0 GB is free" in capsys.readouterr().err
    args = ["sweep", str(small), "--out", str(tmp_path / "s"), "--force", "--backend", "numpy"]
    assert pipeline_main(args) == 0
    assert read_table(tmp_path / "s").height == 2


def test_bad_options(tmp_path, capsys):
    spec = write_spec(tmp_path)
    assert pipeline_main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert "must be at least 1" in capsys.readouterr().err
    both = ["sweep", str(spec), "--out", "x", "--workers", "2", "--scheduler", "tcp://h:1"]
    assert pipeline_main(both) == 2
    assert "not allowed with argument" in capsys.readouterr().err
    big = ["sweep", str(spec), "--out", str(tmp_path / "o"), "--chunk-size", "5000000"]
    assert pipeline_main(big) == 2
    assert "of memory per chunk; use at most" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    assert pipeline_main(["sweep", str(tmp_path / "missing.toml"), "--out", "x"]) == 2
    assert "cannot be read" in capsys.readouterr().err


@pytest.fixture
def tiny(tmp_path):
    spec = write_spec(
        tmp_path, "[axes]\nweight_lb = [3e5, 3.5e5, 4e5, 4.5e5]\ncost_index = [0, 50]\n"
    )
    out = tmp_path / "out"
    run_sweep(spec, out, chunk_size=2, backend="numpy")
    return spec, out


def _refused(capsys, spec, out, message):
    before = {p: (out / p).read_bytes() for p in part_files(out)}
    args = ["sweep", str(spec), "--out", str(out), "--backend", "numpy"]
    assert pipeline_main(args) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert {p: (out / p).read_bytes() for p in part_files(out)} == before


def test_foreign_dir_is_refused(tmp_path, capsys):
    spec = write_spec(tmp_path)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("precious")
    _refused(capsys, spec, out, "is not empty and has no manifest.json")
    assert (out / "thesis.tex").read_text() == "precious"


def test_corrupted_manifest_is_refused(tiny, capsys):
    spec, out = tiny
    (out / "manifest.json").write_text("{not json")
    _refused(capsys, spec, out, "manifest.json is corrupted")
    (out / "manifest.json").write_text('{"format": "something-else"}')
    _refused(capsys, spec, out, "is not an `mrc sweep` manifest")


def test_corrupted_part_is_refused(tiny, capsys):
    spec, out = tiny
    part = out / "points/engine=hbpr/fuel_law=d/part-000001.parquet"
    part.write_bytes(part.read_bytes()[:100])
    _refused(capsys, spec, out, "part-000001.parquet is corrupted")


def test_unknown_file_in_dataset_is_refused(tiny, capsys):
    spec, out = tiny
    (out / "points/engine=hbpr/fuel_law=d/notes.parquet").write_bytes(b"x")
    _refused(capsys, spec, out, "notes.parquet was not written by this sweep")


def test_different_spec_is_refused(tiny, capsys, tmp_path):
    _, out = tiny
    other = write_spec(tmp_path / "other", "[axes]\nweight_lb = [3e5, 3.5e5]\n")
    _refused(capsys, other, out, "holds a different study")
    spec, _ = tiny
    args = ["sweep", str(spec), "--out", str(out), "--chunk-size", "3"]
    assert pipeline_main(args) == 2
    assert "started with chunk size 2" in capsys.readouterr().err


def test_resume_recomputes_missing_parts(tiny):
    """Deleting a committed part (and leaving a stale temporary) is healed by a rerun."""
    spec, out = tiny
    reference = read_table(out), read_table(out, "econ")
    folder = out / "points/engine=hbpr/fuel_law=d"
    (folder / "part-000001.parquet").unlink()
    (folder / ".part-000001.parquet.123-abcdef.tmp").write_bytes(b"half")
    manifest = run_sweep(spec, out, backend="numpy")
    assert manifest["timing"]["runs"][-1]["chunks_run"] == 1
    assert not list(folder.glob(".*.tmp"))
    assert read_table(out).equals(reference[0]) and read_table(out, "econ").equals(reference[1])


def test_small_spec_text_matches_fixture():
    assert load_spec(write_spec_tmp()).n_points == 96


def write_spec_tmp():
    import tempfile
    from pathlib import Path

    folder = Path(tempfile.mkdtemp())
    return write_spec(folder, SMALL_SPEC)


def test_numpy_and_default_backend_agree(small_sweep, tmp_path):
    spec, out = small_sweep
    other = tmp_path / "numpy"
    run_sweep(spec, other, chunk_size=48, backend="numpy")
    left, right = read_table(out), read_table(other)
    for column in left.columns:
        if left.schema[column] == pl.Float64:
            np.testing.assert_allclose(
                left[column].to_numpy(), right[column].to_numpy(), rtol=1e-9, err_msg=column
            )
    assert run_cli("summarize", other, "--by", "engine").returncode == 0


def test_second_sweep_on_a_running_dir_is_refused(tiny, capsys):
    import fcntl

    from pipelines.sweep import LOCK

    spec, out = tiny
    with open(out / LOCK, "a") as held:  # what a running `mrc sweep` holds
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        _refused(capsys, spec, out, "another mrc sweep is running on")
    manifest = run_sweep(spec, out, backend="numpy")  # released: the rerun goes ahead
    assert manifest["status"] == "complete"


@pytest.mark.parametrize("bad_part", ["points", "econ"])
def test_a_chunk_failing_validation_leaves_no_part_behind(tmp_path, bad_part):
    """The commit validates and writes the points and econ parts on two threads, each under a
    temporary name, and renames them only when both are good: a chunk one of whose parts
    fails its schema leaves neither part, nor a temporary file, for readers or a resume."""
    spec = load_spec(write_spec(tmp_path, "[axes]\nweight_lb = [3e5, 4e5]\ncost_index = [0, 50]\n"))
    plan = sweep_module.Plan(spec, str(tmp_path / "out"), 2, "numpy")
    chunk = plan.chunks[0]
    points, econ = sweep_module.compute_chunk(plan, chunk)
    if bad_part == "points":
        points = points.with_columns(pl.lit(1.5).alias("mrc_mach"))
    else:
        econ = econ.with_columns(pl.lit(7.0).alias("cost_index"))
    with pytest.raises(RuntimeError, match=f"{bad_part} chunk failed schema"):
        sweep_module.commit_chunk(plan, chunk, points, econ, 0.0)
    left = [p for p in (tmp_path / "out").rglob("*") if p.is_file()]
    assert left == []
    good_points, good_econ = sweep_module.compute_chunk(plan, chunk)
    sweep_module.commit_chunk(plan, chunk, good_points, good_econ, 0.0)
    names = sorted(
        p.relative_to(tmp_path / "out").parts[0] for p in (tmp_path / "out").rglob("*.parquet")
    )
    assert names == ["econ", "points"]


def test_in_process_sweeps_keep_freed_memory_for_the_next_chunk():
    """`mrc sweep` (in-process) asks glibc to reuse freed chunk arrays rather than fault in
    fresh pages; where the C library is glibc the request is accepted."""
    import platform

    from pipelines.memory import reuse_freed_memory

    assert reuse_freed_memory() is (platform.libc_ver()[0] == "glibc")


def test_polars_allocator_setting_only_before_polars_and_never_over_the_users():
    """The in-process sweep sets polars' jemalloc decay before polars is imported, in that
    process only; once polars is loaded, or where the user set the variable, it is left."""
    probe = (
        "import os, sys\n"
        "from pipelines.memory import POLARS_DECAY, keep_polars_freed_memory\n"
        "assert 'polars' not in sys.modules\n"
        "first = keep_polars_freed_memory()\n"
        "print(first, os.environ['_RJEM_MALLOC_CONF'] == POLARS_DECAY)\n"
        "del os.environ['_RJEM_MALLOC_CONF']\n"
        "import polars\n"
        "print(keep_polars_freed_memory(), POLARS_DECAY in os.environ['_RJEM_MALLOC_CONF'])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "_RJEM_MALLOC_CONF"}
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["True", "True", "False", "False"]
    users = {**env, "_RJEM_MALLOC_CONF": "narenas:1"}
    kept = subprocess.run(
        [sys.executable, "-c", "from pipelines.memory import keep_polars_freed_memory as k; "
         "import os; print(k(), os.environ['_RJEM_MALLOC_CONF'])"],
        capture_output=True, text=True, env=users,
    )  # fmt: skip
    assert kept.stdout.split() == ["False", "narenas:1"], kept.stderr
