"""The benchmark scripts run end to end on small studies and end with their JSON line.

Their speeds are not asserted (this machine is shared and noisy); what is checked is that each
script still runs against the current package and reports numbers that make sense."""

import json
import subprocess
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def last_json_line(*args) -> dict:
    child = subprocess.run(
        [sys.executable, *map(str, args)], capture_output=True, text=True, timeout=600
    )
    assert child.returncode == 0, child.stderr
    return json.loads(child.stdout.strip().splitlines()[-1])


def test_bench_solver_small():
    result = last_json_line(
        BENCHMARKS / "bench_solver.py", "--points", "4000", "--scipy-points", "40"
    )
    assert set(result) >= {
        "mrc_points_per_s",
        "triple_points_per_s",
        "reference_points_per_s",
        "speedup",
        "max_abs_dmach",
        "peak_mb",
    }
    assert result["max_abs_dmach"] <= 1e-6
    assert result["mrc_points_per_s"] > result["reference_points_per_s"] > 0


def test_bench_sweep_small():
    result = last_json_line(
        BENCHMARKS / "bench_sweep.py", "--points", "20000", "--modes", "in-process"
    )
    assert set(result) >= {"points_per_s", "peak_rss_mb", "bytes_per_point"}
    runs = result["runs"]
    assert set(runs) == {"all columns, in-process", "subset, in-process"}
    assert all(run["points"] == 20000 and run["econ_rows"] == 60000 for run in runs.values())
    every, subset = runs["all columns, in-process"], runs["subset, in-process"]
    assert every["bytes_per_point"] > 5 * subset["bytes_per_point"] > 0


def test_bench_write_floor_small():
    result = last_json_line(BENCHMARKS / "bench_write_floor.py", "--points", "20000")
    assert set(result) == {
        "points_per_s",
        "core_us_per_point",
        "user_s",
        "system_s",
        "bytes_per_point",
    }
    assert result["points_per_s"] > 0 and result["bytes_per_point"] > 100
