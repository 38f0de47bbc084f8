"""Without numba the package still imports and runs, on the numpy path, with the same answers."""

import json
import subprocess
import sys

import numpy as np
import polars as pl
import pytest

from mrc_core import cruise_points

# `import numba` (and every numba submodule) raises ImportError in the child process
WITHOUT_NUMBA = "import sys; sys.modules['numba'] = None; from mrc_core.cli import run; "


def run_without_numba(*args):
    code = WITHOUT_NUMBA + f"sys.argv = ['mrc', *{list(map(str, args))!r}]; run()"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)


def test_child_really_has_no_numba():
    code = "import sys; sys.modules['numba'] = None; import numba"
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert child.returncode != 0
    assert "import of numba halted" in child.stderr


def test_point_without_numba_equals_the_kernel():
    child = run_without_numba("point", "--cost-index", "80", "--weight-lb", "380000", "--json")
    assert child.returncode == 0, child.stderr
    data = json.loads(child.stdout)
    kernel = cruise_points(cost_index=80, weight_lb=380000, backend="numba")
    for point in ("mrc", "lrc", "econ", "md", "max_level"):
        assert data[point]["converged"] is True
        for field in ("mach", "range_nm", "sar_nm_per_1000lb", "thrust_margin_lb"):
            expected = float(kernel[point][field])
            assert data[point][field] == pytest.approx(expected, rel=1e-9), (point, field)


def test_sweep_without_numba_records_the_numpy_backend(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        'aircraft = "reference"\n[axes]\naltitude_ft = [31000, 35000]\n'
        "weight_lb = [350000, 400000]\ncost_index = [0, 100]\n"
    )
    out = tmp_path / "out"
    child = run_without_numba("sweep", spec, "--out", out, "--quiet")
    assert child.returncode == 0, child.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert manifest["timing"]["runs"][-1]["backend"] == "numpy"
    points = pl.read_parquet(out / "points", hive_partitioning=True).sort("point_id")
    assert points.height == 4
    expected = cruise_points(
        altitude_ft=points["altitude_ft"].to_numpy(),
        weight_lb=points["weight_lb"].to_numpy(),
        backend="numba",
    )
    np.testing.assert_allclose(points["mrc_mach"].to_numpy(), expected["mrc"]["mach"], rtol=1e-9)
