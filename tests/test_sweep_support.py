"""Shared helpers of the sweep tests: small specs and dataset comparison."""

import os
import subprocess
import sys
from pathlib import Path

import polars as pl

from pipelines.schemas import HIVE_SCHEMA

REPO = Path(__file__).resolve().parent.parent

SMALL_SPEC = """
aircraft = "reference"
[axes]
altitude_ft = [25000, 33000, 41000]
weight_lb = [300000, 450000]
sweep_deg = [25, 35]
engine = ["hbpr", "uhbpr"]
fuel_law = ["d", "c"]
wave_drag = [true, false]
cost_index = [0, 80]
[fixed]
isa_dev_c = 5
"""  # 3*2*2*2*2*2 = 96 points, 192 ECON rows


def write_spec(folder: Path, text: str = SMALL_SPEC, name: str = "spec.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def read_table(out: Path, table: str = "points") -> pl.DataFrame:
    df = pl.read_parquet(
        out / table / "**" / "*.parquet", hive_partitioning=True, hive_schema=HIVE_SCHEMA
    )
    keys = ["point_id", "cost_index"] if table == "econ" else ["point_id"]
    return df.sort(keys)


def part_files(out: Path) -> list[str]:
    return sorted(
        p.relative_to(out).as_posix()
        for d in ("points", "econ")
        if (out / d).exists()
        for p in (out / d).rglob("*")
        if p.is_file()
    )


def assert_same_dataset(a: Path, b: Path) -> None:
    assert part_files(a) == part_files(b)
    for table in ("points", "econ"):
        if not (a / table).exists():
            assert not (b / table).exists()
            continue
        left, right = read_table(a, table), read_table(b, table)
        assert left.equals(right, null_equal=True), table


def run_cli(*args, timeout=300, **kwargs) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run(
        [sys.executable, "-m", "pipelines.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=REPO,
        env=env,
        **kwargs,
    )
