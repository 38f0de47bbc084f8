"""The floor that writing the dataset sets under `mrc sweep`, whatever the solver's speed.

    python benchmarks/bench_write_floor.py                # 10,000,000 points, every column
    python benchmarks/bench_write_floor.py --points 1000000 --columns mrc_mach,econ_mach

Runs `bench_sweep`'s study in-process, as `mrc sweep` does (same allocator settings, same
chunks, tables, pandera validation, parquet encode, temporary files and renames), with one
change: every chunk's solve is replaced by the results of an earlier solve of a chunk of the
same size, engine, fuel law and drag model, computed before the clock starts. What is left is
the cost of the output alone. Prints the points per second of that run and the core time it took per
point (user and system, over both cores). At 1,000,000 points/s two cores have 2.0 core-µs per
point for everything; where the output alone takes that, no solver can reach it on this
machine. Ends with one JSON line {"points_per_s", "core_us_per_point", "user_s", "system_s",
"bytes_per_point"}.
"""

import argparse
import json
import resource
import shutil
import time

from pipelines import memory

memory.keep_polars_freed_memory()  # before polars is imported, as an in-process `mrc sweep`
memory.reuse_freed_memory()

import numpy as np  # noqa: E402
from bench_sweep import OUT, spec_text  # noqa: E402

from pipelines import sweep  # noqa: E402
from pipelines.spec import load_spec  # noqa: E402


def presolved(plan):
    """A `solve_chunk` that returns, for each chunk, an earlier solve's results for a chunk of
    the same size, engine, fuel law and drag model (its point ids the chunk's own): all
    computed now."""
    solve = sweep.solve_chunk
    block = plan.group_size // len(plan.spec.axes["wave_drag"])  # one drag model's points

    def kind(chunk):
        wave = (chunk.start - chunk.group * plan.group_size) // block
        return chunk.rows, chunk.engine, chunk.fuel_law, wave

    solved = {}
    for chunk in plan.chunks:
        if kind(chunk) not in solved:
            solved[kind(chunk)] = solve(plan, chunk)

    def replay(plan, chunk):
        s = solved[kind(chunk)]
        ids = np.arange(chunk.start, chunk.stop, dtype=np.int64)
        return sweep.SolvedChunk(ids, s.axes, s.fixed, s.point_fields, s.econ_fields)

    return replay


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=10_000_000)
    parser.add_argument("--columns", default="", help="comma-separated (default: every column)")
    args = parser.parse_args()
    columns = [c for c in args.columns.split(",") if c] or None
    text, _ = spec_text(args.points, columns)
    OUT.mkdir(parents=True, exist_ok=True)
    spec_path = OUT / "bench-write-floor.toml"
    spec_path.write_text(text)
    spec = load_spec(spec_path)
    out = OUT / "bench-write-floor"
    shutil.rmtree(out, ignore_errors=True)

    plan, _, _ = sweep.prepare(spec, out)
    sweep.solve_chunk = presolved(plan)
    shutil.rmtree(out, ignore_errors=True)
    before, started = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    sweep.run_sweep(spec, out, quiet=True)
    seconds = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_SELF)
    size = sweep.dataset_bytes(out)
    shutil.rmtree(out, ignore_errors=True)

    user, system = after.ru_utime - before.ru_utime, after.ru_stime - before.ru_stime
    n = spec.n_points
    result = {
        "points_per_s": round(n / seconds, 1),
        "core_us_per_point": round((user + system) / n * 1e6, 3),
        "user_s": round(user, 2),
        "system_s": round(system, 2),
        "bytes_per_point": round(size / n, 1),
    }
    label = ", ".join(columns) if columns else "every output column"
    print(f"study: {n:,} design points, {label}; solves replayed, not timed")
    print(
        f"  output alone: {result['points_per_s']:>12,.0f} points/s  {seconds:6.1f} s  "
        f"user {user:5.1f} s  system {system:5.1f} s  = {result['core_us_per_point']:.2f} "
        f"core-µs per point (1,000,000 points/s on 2 cores allows 2.0)"
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
