"""End-to-end `mrc sweep` benchmark: an N-point study with 3 cost indices, to parquet.

    python benchmarks/bench_sweep.py                 # 10,000,000 points, in-process and --workers 2
    python benchmarks/bench_sweep.py --points 1000000 --modes in-process
    python benchmarks/bench_sweep.py --points 100000000 --modes in-process --all-columns no

Each study runs twice per mode: with every output column (the default dataset) and with the
`--subset` columns (default mrc_mach, mrc_range_nm, lrc_mach, econ_mach: what a designer
screening a large study keeps). Each run is `python -m pipelines.cli sweep SPEC --out
data/sweeps/bench-<mode>` in a subprocess; peak RSS is the largest sum of RSS over the process
tree (driver + Dask workers), sampled every 0.1 s (PSS every 0.5 s: pages the processes share
counted once). Prints points/s, peak RSS and bytes on disk per run and ends with one JSON line
{"points_per_s", "peak_rss_mb", "bytes_per_point", ...}: points/s and bytes of the fastest
all-column mode (or of the subset when all columns are not run), `subset_points_per_s` of the
fastest subset mode, RSS the largest of all runs. Before it, the issue's targets beside this
run's values (`targets.report_targets`: printed, not asserted).
"""

import argparse
import json
import math
import shutil
import subprocess
import sys
import time
from pathlib import Path

import psutil
from targets import report_targets

REPO = Path(__file__).resolve().parent.parent
OUT = REPO / "data" / "sweeps"
SUBSET = ("mrc_mach", "mrc_range_nm", "lrc_mach", "econ_mach")


def spec_text(points: int, columns: list[str] | None) -> tuple[str, int]:
    """A factorial spec of about `points` points: 2 engines x 2 drag models x 5 sweeps x 5 areas x
    100 altitudes x W weights (W chosen to reach the size), CI 0/50/100."""
    per_weight = 2 * 2 * 5 * 5 * 100
    weights = max(1, round(points / per_weight))
    if weights == 1 and points < per_weight:
        altitudes = max(1, points // (2 * 2 * 5 * 5))
    else:
        altitudes = 100
    step_alt = 16000 / max(altitudes - 1, 1)
    alt = [round(25000 + i * step_alt, 3) for i in range(altitudes)]
    wts = [round(250000 + i * 200000 / max(weights - 1, 1), 3) for i in range(weights)]
    lines = [
        'aircraft = "reference"',
        f'description = "benchmark, {len(alt) * len(wts) * 100:,} points"',
    ]
    if columns:
        lines.append("columns = " + json.dumps(columns))
    lines += [
        "[axes]",
        f"altitude_ft = {json.dumps(alt)}",
        f"weight_lb = {json.dumps(wts)}",
        "wing_area_ft2 = [2700, 2900, 3100, 3300, 3500]",
        "sweep_deg = [27, 30, 33, 36, 39]",
        'engine = ["hbpr", "uhbpr"]',
        'fuel_law = ["d"]',
        "wave_drag = [true, false]",
        "cost_index = [0, 50, 100]",
    ]
    return "\n".join(lines) + "\n", len(alt) * len(wts) * 100


def tree_memory(proc: psutil.Process, with_pss: bool) -> tuple[int, int]:
    """RSS and (`with_pss`, a walk of every mapping: slower) PSS summed over the process tree.
    Dask workers forked from the worker server share its pages: RSS counts them once per
    process, PSS splits them among the sharers."""
    rss = pss = 0
    try:
        for p in [proc] + proc.children(recursive=True):
            try:
                info = p.memory_full_info() if with_pss else p.memory_info()
                rss += info.rss
                pss += info.pss if with_pss else 0
            except psutil.Error:
                pass
    except psutil.Error:
        pass
    return rss, pss


def run(spec: Path, out: Path, extra: list[str]) -> dict:
    if out.exists():
        shutil.rmtree(out)
    args = [sys.executable, "-m", "pipelines.cli", "sweep", str(spec), "--out", str(out)]
    args += ["--quiet", "--force", *extra]
    started = time.perf_counter()
    proc = subprocess.Popen(args, cwd=REPO)
    watched = psutil.Process(proc.pid)
    peak = peak_pss = samples = 0
    while proc.poll() is None:
        rss, pss = tree_memory(watched, with_pss=samples % 5 == 0)
        peak, peak_pss, samples = max(peak, rss), max(peak_pss, pss), samples + 1
        time.sleep(0.1)
    seconds = time.perf_counter() - started
    if proc.returncode != 0:
        raise SystemExit(f"sweep failed with status {proc.returncode}")
    manifest = json.loads((out / "manifest.json").read_text())
    points = manifest["rows"]["points"]
    size = sum(p.stat().st_size for p in out.rglob("*.parquet"))
    return {
        "points": points,
        "econ_rows": manifest["rows"]["econ"],
        "seconds": round(seconds, 2),
        "points_per_s": round(points / seconds, 1),
        "peak_rss_mb": round(peak / 2**20, 1),
        "peak_pss_mb": round(peak_pss / 2**20, 1),
        "bytes_on_disk": size,
        "bytes_per_point": round(size / points, 1),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=10_000_000)
    parser.add_argument("--modes", default="in-process,workers-2", help="comma-separated")
    parser.add_argument("--subset", default=",".join(SUBSET), help="comma-separated columns")
    parser.add_argument("--all-columns", choices=("yes", "no"), default="yes")
    parser.add_argument("--backend", default="auto")
    parser.add_argument("--keep", action="store_true", help="keep the datasets")
    args = parser.parse_args(argv)
    studies = {}
    if args.all_columns == "yes":
        studies["all columns"] = None
    if args.subset:
        studies["subset"] = args.subset.split(",")
    OUT.mkdir(parents=True, exist_ok=True)
    results = {}
    for study, columns in studies.items():
        text, points = spec_text(args.points, columns)
        spec = OUT / f"bench-spec-{'all' if columns is None else 'subset'}.toml"
        spec.write_text(text)
        kept = "every output column" if columns is None else ", ".join(columns)
        print(f"study: {points:,} design points x 3 cost indices, {kept} ({spec})")
        for mode in args.modes.split(","):
            extra = ["--backend", args.backend]
            if mode.startswith("workers-"):
                extra += ["--workers", mode.split("-", 1)[1]]
            out = OUT / f"bench-{mode}"
            result = run(spec, out, extra)
            results[f"{study}, {mode}"] = result
            print(
                f"{mode:>12}: {result['points_per_s']:>12,.0f} points/s  "
                f"{result['seconds']:8.1f} s  peak RSS {result['peak_rss_mb']:8,.0f} MB "
                f"(PSS {result['peak_pss_mb']:,.0f} MB)  "
                f"{result['bytes_on_disk'] / 1e9:6.2f} GB on disk "
                f"({result['bytes_per_point']:.1f} B/point)"
            )
            if not args.keep:
                shutil.rmtree(out)

    def best(study):
        runs = [r for k, r in results.items() if k.startswith(study + ",")]
        return max(runs, key=lambda r: r["points_per_s"]) if runs else None

    headline = best("all columns") or best("subset")
    subset = best("subset")
    summary = {
        "points_per_s": headline["points_per_s"],
        "peak_rss_mb": max(r["peak_rss_mb"] for r in results.values()),
        "peak_pss_mb": max(r["peak_pss_mb"] for r in results.values()),
        "bytes_per_point": headline["bytes_per_point"],
        "subset_points_per_s": subset["points_per_s"] if subset else None,
        "subset_seconds": subset["seconds"] if subset else None,
        "points": args.points,
        "runs": results,
    }
    rate, whole = "{:,.0f}/s".format, "{:,.0f}".format
    rows = [(f"{k}, points/s", r["points_per_s"], "≥", 1e6, rate) for k, r in results.items()]
    rows.append(("peak RSS of any run, MB", summary["peak_rss_mb"], "≤", 2048.0, whole))
    if args.points < 10_000_000:
        print("(the targets are stated for the 10 M-point study; this one is smaller)")
    if subset and subset["points"] >= 10_000_000:  # 100 M points, a column subset, < 3 min
        measured = subset["points"] >= 100_000_000
        seconds = subset["seconds"] if measured else 100e6 / subset["points_per_s"]
        label = "100 M subset, s" + ("" if measured else " (from this rate)")
        rows.append((label, seconds, "≤", 180.0, whole))
    report_targets(rows)
    print(json.dumps(summary, separators=(", ", ": ")))
    return 0 if math.isfinite(summary["points_per_s"]) else 1


if __name__ == "__main__":
    sys.exit(main())
