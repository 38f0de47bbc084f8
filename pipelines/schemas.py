"""pandera (`pandera.polars`) schemas of a sweep's input frame and its two output tables.

Importable so that notebooks and other tools validate what they read::

    import polars as pl
    from pipelines.schemas import points_schema, econ_schema
    df = pl.read_parquet("DIR/points/**/*.parquet", hive_partitioning=True, hive_schema=HIVE_SCHEMA)
    points_schema(df.columns).validate(df)   # a DataFrame: dtypes *and* data checks

(`validate` of a LazyFrame checks the schema only; collect first, or set
`PANDERA_VALIDATION_DEPTH=SCHEMA_AND_DATA`, to run the data checks.)

Dataset layout written by `mrc sweep SPEC.toml --out DIR` (others depend on these names):

`DIR/points/engine=<name>/fuel_law=<law>/part-NNNNNN.parquet` — one row per design point:
  - `point_id` (int64): the point's index in the full factorial order of the non-CI axes, outermost
    first: engine, fuel_law, wave_drag, sweep_deg, wing_area_ft2, weight_lb, altitude_ft (the
    last varies fastest; each axis in the order its values are listed in the spec).
  - inputs: `altitude_ft`, `weight_lb`, `wing_area_ft2`, `sweep_deg` (float64), `engine` (str),
    `bpr` (float64), `fuel_law` (str), `wave_drag` (bool), and the fixed inputs `isa_dev_c`,
    `reserve_fraction`, `fuel_lb`, `korn_technology_factor`, `thickness_ratio` (float64),
    `engines_operating` (int64).
  - outputs: `mrc_<field>`, `lrc_<field>`, `max_level_<field>` for every field of
    `mrc_core.cruise.POINT_FIELDS`: mach, tas_kt, sar_nm_per_1000lb, range_nm,
    fuel_flow_lb_per_h, cl, cd, cd_parasitic, cd_induced, cd_wave, wave_drag_fraction, mach_cr,
    mach_dd, drag_lb, thrust_available_lb, thrust_margin_lb (float64, null where the solve did
    not converge), thrust_feasible, above_mmo, converged (bool), iterations (int64).
    The spec's optional `columns` list keeps a subset of the outputs; inputs are always kept.
`DIR/econ/engine=<name>/fuel_law=<law>/part-NNNNNN.parquet` — tidy, one row per (point, CI):
  `point_id`, `cost_index` (float64) and `econ_<field>` for every field of POINT_FIELDS in the
  file, and the partition keys `engine`, `fuel_law` (str) from the path. Written only when the
  spec has a `cost_index` axis. Part NNNNNN of econ holds the ECON rows of part NNNNNN of points.
`DIR/manifest.json` — spec, spec hash, package version, row counts, timing, per-chunk status.

A points part file carries its partition keys as columns as well, so one read alone is complete;
the econ parts, three or more rows per point, leave them to the path (writing the two constant
string columns again would cost a tenth of a sweep's time). Read the tables as hive datasets:
polars with `hive_partitioning=True, hive_schema=HIVE_SCHEMA` (the keys as strings, whatever
the engine's name), pyarrow with `partitioning="hive"`. `econ_schema` validates such a read;
the sweep checks each econ part as written, `econ_schema(...).remove_columns(PARTITION_KEYS)`
(the keys are checked in the chunk's points part).
"""

import numpy as np
import pandera.polars as pa
import polars as pl

from mrc_core.cruise import (
    ALTITUDE_RANGE_FT,
    AREA_RANGE_FT2,
    COST_INDEX_MAX,
    POINT_FIELDS,
    SWEEP_RANGE_DEG,
    WEIGHT_RANGE_LB,
)
from mrc_core.fuel import FUEL_LAWS

PARTITION_KEYS = ("engine", "fuel_law")
HIVE_SCHEMA = {key: pl.String for key in PARTITION_KEYS}  # the partition keys' dtype on read
# Factorial order of the non-CI axes, outermost first (point_id = C-order index).
AXIS_ORDER = (
    "engine",
    "fuel_law",
    "wave_drag",
    "sweep_deg",
    "wing_area_ft2",
    "weight_lb",
    "altitude_ft",
)
NUMERIC_AXES = ("altitude_ft", "weight_lb", "wing_area_ft2", "sweep_deg")
FIXED_FLOAT_COLUMNS = (
    "isa_dev_c",
    "reserve_fraction",
    "fuel_lb",
    "korn_technology_factor",
    "thickness_ratio",
)
FIXED_COLUMNS = FIXED_FLOAT_COLUMNS + ("engines_operating",)
INPUT_COLUMNS = (
    "point_id",
    "altitude_ft",
    "weight_lb",
    "wing_area_ft2",
    "sweep_deg",
    "engine",
    "bpr",
    "fuel_law",
    "wave_drag",
) + FIXED_COLUMNS
POINT_OUTPUTS = ("mrc", "lrc", "max_level")
BOOL_FIELDS = ("thrust_feasible", "above_mmo", "converged")
INT_FIELDS = ("iterations",)
OUTPUT_COLUMNS = tuple(f"{pt}_{f}" for pt in POINT_OUTPUTS for f in POINT_FIELDS)
ECON_KEYS = ("point_id", "cost_index", "engine", "fuel_law")
ECON_COLUMNS = tuple(f"econ_{f}" for f in POINT_FIELDS)
ALL_OUTPUTS = OUTPUT_COLUMNS + ECON_COLUMNS


def field_of(column: str) -> str:
    """`mrc_range_nm` → `range_nm` (the POINT_FIELDS name of an output column)."""
    for prefix in ("max_level_", "mrc_", "lrc_", "econ_"):
        if column.startswith(prefix):
            return column[len(prefix) :]
    raise ValueError(f"{column!r} is not an output column")


def output_dtype(column: str):
    name = field_of(column)
    if name in BOOL_FIELDS:
        return pl.Boolean
    if name in INT_FIELDS:
        return pl.Int64
    return pl.Float64


def _output_column(column: str) -> pa.Column:
    name = field_of(column)
    dtype = output_dtype(column)
    if dtype is pl.Boolean:
        return pa.Column(dtype, nullable=False)
    if dtype is pl.Int64:
        return pa.Column(dtype, pa.Check.ge(0), nullable=False)
    checks = []
    # Data checks on the headline columns only (each check is a pass over the chunk).
    if name == "mach":
        checks = [pa.Check.in_range(0.0, 1.0, include_min=False)]
    elif name in ("range_nm", "sar_nm_per_1000lb"):
        checks = [pa.Check.gt(0.0)]
    return pa.Column(dtype, checks, nullable=True)


def _input_columns(spec=None) -> dict[str, pa.Column]:
    """Input columns; with a spec, each axis column is also checked against the spec's values."""

    def allowed(name):
        if spec is None:
            return []
        return [pa.Check.isin(list(spec.axis_values(name)))]

    ranges = {
        "altitude_ft": ALTITUDE_RANGE_FT,
        "weight_lb": WEIGHT_RANGE_LB,
        "wing_area_ft2": AREA_RANGE_FT2,
        "sweep_deg": SWEEP_RANGE_DEG,
    }
    point_id_checks = [pa.Check.ge(0), _unique_check(pl.col("point_id"), "unique_point_id")]
    columns = {"point_id": pa.Column(pl.Int64, point_id_checks, nullable=False)}
    for name, (low, high) in ranges.items():
        checks = [pa.Check.in_range(low, high)] + allowed(name)
        columns[name] = pa.Column(pl.Float64, checks, nullable=False)
    columns["engine"] = pa.Column(pl.String, allowed("engine"), nullable=False)
    columns["bpr"] = pa.Column(pl.Float64, pa.Check.ge(0.0), nullable=False)
    # a spec's fuel laws are among FUEL_LAWS (load_spec checks), so one isin pass is enough
    fuel_checks = allowed("fuel_law") or [pa.Check.isin(list(FUEL_LAWS))]
    columns["fuel_law"] = pa.Column(pl.String, fuel_checks, nullable=False)
    columns["wave_drag"] = pa.Column(pl.Boolean, allowed("wave_drag"), nullable=False)
    for name in FIXED_FLOAT_COLUMNS:
        columns[name] = pa.Column(pl.Float64, nullable=False)
    columns["engines_operating"] = pa.Column(pl.Int64, pa.Check.ge(1), nullable=False)
    return columns


def input_schema(spec=None) -> pa.DataFrameSchema:
    """The spec-derived input frame: one row per design point, the axis and fixed columns."""
    return pa.DataFrameSchema(_input_columns(spec), strict=True, name="sweep_inputs")


def points_schema(columns=None, spec=None) -> pa.DataFrameSchema:
    """The `DIR/points/` table. `columns`: the output columns present (default: all)."""
    outputs = OUTPUT_COLUMNS if columns is None else [c for c in columns if c in OUTPUT_COLUMNS]
    schema = _input_columns(spec)
    schema.update({c: _output_column(c) for c in outputs})
    return pa.DataFrameSchema(schema, strict=True, name="sweep_points")


def econ_schema(columns=None, spec=None) -> pa.DataFrameSchema:
    """The `DIR/econ/` table, unique on (point_id, cost_index)."""
    outputs = ECON_COLUMNS if columns is None else [c for c in columns if c in ECON_COLUMNS]
    ci_checks = [pa.Check.in_range(0.0, COST_INDEX_MAX)]
    if spec is not None:
        ci_checks.append(pa.Check.isin(list(spec.cost_index)))
    inputs = _input_columns(spec)
    schema = {
        "point_id": pa.Column(pl.Int64, pa.Check.ge(0), nullable=False),
        "cost_index": pa.Column(pl.Float64, ci_checks, nullable=False),
        "engine": inputs["engine"],
        "fuel_law": inputs["fuel_law"],
    }
    schema.update({c: _output_column(c) for c in outputs})
    if spec is None:
        return pa.DataFrameSchema(
            schema, strict=True, unique=["point_id", "cost_index"], name="sweep_econ"
        )
    unique = _unique_point_and_cost_index(spec.cost_index)
    return pa.DataFrameSchema(schema, checks=[unique], strict=True, name="sweep_econ")


def econ_rules(spec) -> list[pl.Expr]:
    """`one_pass_schema` rules for the frame checks of `econ_schema(columns, spec)`: rows in
    increasing (point_id, cost_index) order, with the spec's cost-index order as the sweep
    writes them, prove the pairs unique."""
    values = [float(ci) for ci in spec.cost_index]
    if all(a < b for a, b in zip(values, values[1:], strict=False)):
        point, ci = pl.col("point_id"), pl.col("cost_index")
        step, ci_step = point.diff(), ci.diff()
        ordered = ((step > 0) | ((step == 0) & (ci_step > 0))).slice(1).all(ignore_nulls=False)
        return [ordered & (point.null_count() == 0) & (ci.null_count() == 0)]
    return [_increasing(_point_and_cost_index_key(values))]


def _increasing(key: pl.Expr) -> pl.Expr:
    """True where `key` strictly increases down the frame (which proves its values distinct)."""
    return (key.diff().slice(1) > 0).all(ignore_nulls=False) & (key.null_count() == 0)


def _unique_check(key: pl.Expr, name: str) -> pa.Check:
    """No two rows share `key`. A sweep writes its rows in key order, so the check first asks
    whether the keys strictly increase (one O(n) pass, which proves them distinct) and counts
    distinct keys only when they do not (a frame read back in another order, say)."""

    def check(data) -> bool:
        keys = data.lazyframe.select(key.alias("key"))
        k = pl.col("key")
        if keys.select(_increasing(k)).collect().item():
            return True
        return keys.select(k.n_unique() == pl.len()).collect().item()

    return pa.Check(check, name=name)


# Sufficient conditions of the custom checks, for `one_pass_schema`: keys in increasing order.
_CUSTOM_RULES = {"unique_point_id": _increasing(pl.col("point_id"))}


def _rule(check: pa.Check, column: str) -> pl.Expr:
    """A builtin pandera column check as the polars expression its polars backend evaluates,
    reduced to one boolean (nulls pass, as pandera's `ignore_na` default lets them)."""
    if check.name in _CUSTOM_RULES:
        return _CUSTOM_RULES[check.name]
    col, stats = pl.col(column), check.statistics
    if check.name == "in_range":
        low = col.ge(stats["min_value"]) if stats["include_min"] else col.gt(stats["min_value"])
        high = col.le(stats["max_value"]) if stats["include_max"] else col.lt(stats["max_value"])
        rule = low & high
    elif check.name == "isin":
        rule = col.is_in(stats["allowed_values"])
    elif check.name == "greater_than":
        rule = col.gt(stats["min_value"])
    elif check.name == "greater_than_or_equal_to":
        rule = col.ge(stats["min_value"])
    else:
        raise ValueError(f"no one-pass rule for check {check.name!r} of column {column!r}")
    return rule.fill_null(True).all()


def one_pass_schema(schema: pa.DataFrameSchema, frame_rules=()) -> pa.DataFrameSchema:
    """`schema` with all its data checks in one pandera frame check, one polars query: every
    column check, the null check of every non-nullable column, and `frame_rules` (boolean
    expressions standing for `schema`'s frame checks). Same columns, dtypes and strictness.

    Passing it implies passing `schema`, at a fraction of the cost (pandera runs each check of
    `schema` as its own query). The converse need not hold (a unique check's rule asks for keys
    in increasing order), so `validate` runs `schema` for the verdict where this one fails.
    A schema with frame checks needs `frame_rules` for them, and one with `unique=` is refused
    (no rule stands for it), so that the implication holds."""
    if schema.unique or (schema.checks and not frame_rules):
        raise ValueError(f"one_pass_schema: no rules for the frame checks of {schema.name}")
    rules = []
    for name, column in schema.columns.items():
        if not column.nullable:
            rules.append(pl.col(name).null_count() == 0)
        rules += [_rule(check, name) for check in column.checks]
    rules += list(frame_rules)
    every = pl.all_horizontal([rule.alias(f"rule_{i}") for i, rule in enumerate(rules)])

    def all_rules(data) -> pl.LazyFrame:
        return data.lazyframe.select(every.alias("all_rules"))

    columns = {name: pa.Column(c.dtype, nullable=True) for name, c in schema.columns.items()}
    check = pa.Check(all_rules, name=f"{schema.name}_data_checks")
    return pa.DataFrameSchema(columns, checks=[check], strict=schema.strict, name=schema.name)


def validate(table: pl.DataFrame, schema: pa.DataFrameSchema, fast: pa.DataFrameSchema) -> None:
    """Validate `table` against `schema` (data checks included; SchemaError if it fails), by
    its `one_pass_schema` `fast` first and by `schema` itself only where `fast` fails."""
    import pandera.errors

    try:
        fast.validate(table, lazy=False)
    except (pandera.errors.SchemaError, pandera.errors.SchemaErrors):
        schema.validate(table, lazy=False)


def _unique_point_and_cost_index(cost_indices) -> pa.Check:
    """No two rows share (point_id, cost_index), for a spec's cost indices: the integer key
    point_id·C + (position of the cost index in the spec) is one-to-one on valid rows (an
    exact int64 key is much faster than pandera's generic multi-column `unique`)."""
    key = _point_and_cost_index_key([float(ci) for ci in cost_indices])
    return _unique_check(key, "unique_point_id_and_cost_index")


def _point_and_cost_index_key(values) -> pl.Expr:
    position = pl.col("cost_index").replace_strict(
        values, list(range(len(values))), default=None, return_dtype=pl.Int64
    )
    return pl.col("point_id") * len(values) + position


def numpy_dtype(column: str):
    """numpy dtype of a points/econ column as the sweep produces it."""
    if column in ("engine", "fuel_law"):
        return np.dtype(object)
    if column == "wave_drag":
        return np.dtype(bool)
    if column in ("point_id", "engines_operating"):
        return np.dtype(np.int64)
    if column in ALL_OUTPUTS:
        return {pl.Boolean: np.dtype(bool), pl.Int64: np.dtype(np.int64)}.get(
            output_dtype(column), np.dtype(np.float64)
        )
    return np.dtype(np.float64)


__all__ = [
    "ALL_OUTPUTS",
    "AXIS_ORDER",
    "ECON_COLUMNS",
    "HIVE_SCHEMA",
    "INPUT_COLUMNS",
    "OUTPUT_COLUMNS",
    "PARTITION_KEYS",
    "econ_rules",
    "econ_schema",
    "input_schema",
    "one_pass_schema",
    "points_schema",
    "validate",
]
