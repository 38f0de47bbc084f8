"""`mrc summarize DIR`: the best design per group by range and by SAR, with lazy polars queries.

Only the needed columns of `DIR/points/` are scanned (projection and predicate pushdown into the
parquet files, streaming engine), so a dataset larger than memory is summarised without being
loaded.
"""

import json
from pathlib import Path

import polars as pl

from .schemas import AXIS_ORDER, HIVE_SCHEMA, POINT_OUTPUTS
from .spec import did_you_mean
from .sweep import POINTS_DIR, SweepError, read_manifest

METRICS = {"range": "range_nm", "sar": "sar_nm_per_1000lb"}
DESIGN_COLUMNS = ("point_id",) + tuple(reversed(AXIS_ORDER)) + ("bpr",)
BY_COLUMNS = DESIGN_COLUMNS[1:]  # what --by may group on: the study's axes (and bpr)


def incomplete_note(manifest: dict, committed: int | None = None) -> str | None:
    """None for a complete sweep; else what `mrc summarize` and `mrc report` say about it: the
    manifest's status stays "running" until every chunk is committed, so it is also that of a
    killed run. `committed`, the design points read, is compared with the study's total."""
    if manifest.get("status") == "complete":
        return None
    note = "sweep not complete: committed chunks only"
    total = manifest.get("rows", {}).get("points")
    if committed is not None and isinstance(total, int):
        note += f", {committed:,} of {total:,} design points"
    return note + " — still running, or stopped: rerun the same `mrc sweep` to resume"


def check_by(by) -> list[str]:
    """The --by columns, each an axis of the study and given once (ValueError otherwise)."""
    by = [b for b in by if b]
    valid = ", ".join(BY_COLUMNS)
    for column in by:
        if column not in BY_COLUMNS:
            raise ValueError(
                f"--by column {column!r} is not an axis of the study"
                f"{did_you_mean(column, BY_COLUMNS)}; group by one or more of: {valid}"
            )
    repeated = sorted({c for c in by if by.count(c) > 1}, key=by.index)
    if repeated:
        raise ValueError(
            f"--by = {','.join(by)!r} names {', '.join(repr(c) for c in repeated)} more than "
            f"once; give each column once (of: {valid})"
        )
    return by


def scan_points(out) -> pl.LazyFrame:
    """A LazyFrame over a sweep's points table (hive partitions engine=/fuel_law=)."""
    out = Path(out)
    read_manifest(out)  # refuses a directory that is not a sweep
    root = out / POINTS_DIR
    if not any(root.rglob("*.parquet")):
        raise SweepError(f"{out} has no committed points yet")
    return pl.scan_parquet(
        root / "**" / "*.parquet", hive_partitioning=True, hive_schema=HIVE_SCHEMA
    )


def best_designs(
    out, by=("engine", "fuel_law"), point: str = "mrc", feasible: bool = False
) -> pl.DataFrame:
    """Per group of `by`: the design with the largest `<point>_range_nm` and the largest SAR.

    Points whose solve did not converge are ignored; with `feasible`, so are those without thrust
    for the speed (`thrust_feasible`) or above M_MO.
    """
    if point not in POINT_OUTPUTS:
        raise ValueError(f"--point = {point!r} is not one of: {', '.join(POINT_OUTPUTS)}")
    by = check_by(by)
    lf = scan_points(out)
    names = lf.collect_schema().names()
    for column in by:
        if column not in names:
            raise ValueError(
                f"--by column {column!r} is not in the dataset{did_you_mean(column, names)}; "
                f"group by input columns such as {', '.join(DESIGN_COLUMNS[1:])}"
            )
    mach = f"{point}_mach"
    needed = [f"{point}_{field}" for field in METRICS.values()] + [f"{point}_converged"]
    missing = [c for c in needed if c not in names]
    if missing:
        raise ValueError(
            f"{out} has no column {missing[0]!r} (the spec's `columns` left it out); "
            "summarize needs the range, SAR and converged columns of the chosen --point"
        )
    keep = [c for c in DESIGN_COLUMNS if c in names and c not in by]
    if mach in names:
        keep.append(mach)
    condition = pl.col(f"{point}_converged")
    if feasible:
        for flag, want in (("thrust_feasible", True), ("above_mmo", False)):
            column = f"{point}_{flag}"
            if column not in names:
                raise ValueError(f"--feasible needs the column {column!r}, not in {out}")
            condition &= pl.col(column) == want
    frames = []
    for label, field in METRICS.items():
        metric = f"{point}_{field}"
        others = [c for c in needed[:2] if c != metric]
        cols = keep + [metric] + others
        query = lf.filter(condition & pl.col(metric).is_not_null()).select(by + cols)
        best = pl.col(cols).top_k_by(metric, 1).first()
        query = query.group_by(by).agg(best) if by else query.select(best)
        query = query.with_columns(pl.lit(label).alias("best_by"))
        frames.append(query)
    result = pl.concat(frames, how="diagonal").collect(engine="streaming")
    order = by + ["best_by"] + [c for c in result.columns if c not in by and c != "best_by"]
    return result.select(order).sort(by + ["best_by"])


def _format(value) -> str:
    """Whole numbers without decimals (41,000; 30), others to 0.1 above 1,000, to two decimals
    above 10 (52.83, 61.70: a SAR) and to 4 significant digits below (bpr 4.9, M 0.8764)."""
    if value is None:
        return "—"
    if isinstance(value, float):
        if value.is_integer():
            return f"{value:,.0f}"
        if abs(value) >= 1000:
            return f"{value:,.1f}"
        return f"{value:.2f}" if abs(value) >= 10 else f"{value:.4g}"
    return str(value)


def run_summarize(args) -> int:
    by = [c.strip() for c in args.by.split(",")] if args.by else []
    table = best_designs(args.dir, by=by, point=args.point, feasible=args.feasible)
    if args.json:
        print(json.dumps(table.to_dicts()))
        return 0
    manifest = read_manifest(args.dir)
    title = f"best {args.point.upper()} designs in {args.dir}"
    note = None
    if manifest.get("status") != "complete":
        note = incomplete_note(manifest, scan_points(args.dir).select(pl.len()).collect().item())
    if note:
        title += f" ({note})"
    print(title)
    pt = args.point
    for row in table.iter_rows(named=True):
        group = " ".join(f"{c}={_format(row[c])}" for c in by) or "all points"
        metric = f"{pt}_range_nm" if row["best_by"] == "range" else f"{pt}_sar_nm_per_1000lb"
        unit = "nm" if row["best_by"] == "range" else "nm/1000 lb"
        head = f"{group}  best {row['best_by']}: {_format(row[metric])} {unit}"
        if f"{pt}_mach" in row:
            head += f" at M {row[f'{pt}_mach']:.4f}"
        design = " ".join(
            f"{c}={_format(row[c])}" for c in DESIGN_COLUMNS[1:] if c in row and c not in by
        )
        print(f"  {head}  (point {row['point_id']}: {design})")
    return 0
