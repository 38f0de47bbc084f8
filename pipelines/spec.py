"""Sweep specs: a TOML file naming the airplane, the axes of a factorial study and fixed inputs.

```toml
aircraft = "reference"            # built-in name or a .toml path (relative to the spec file)
description = "free text"         # optional
columns = ["mrc_*", "econ_mach"]  # optional: keep only these outputs (names or glob patterns)
chunk_size = 250000               # optional: design points per part file
[axes]                            # each a list, a single value, or {start, stop, step} (inclusive)
altitude_ft = { start = 25000, stop = 41000, step = 2000 }
weight_lb = [300000, 400000, 500000]
wing_area_ft2 = [3100]
sweep_deg = [25, 35]
engine = ["hbpr", "uhbpr"]        # engine names of the airplane ... or instead:
# bpr = [4.9, 10.0]               # ... bypass ratios, each matched to the airplane's engine with it
fuel_law = ["d"]
wave_drag = [true, false]
cost_index = [0, 50, 100]         # ECON rows in DIR/econ/
[fixed]                           # scalars; an axis name here is a one-value axis
isa_dev_c = 0
reserve_fraction = 0.10
```

An axis left out takes the airplane's value (altitude 33,000 ft, weight = MTOW, the wing's area and
sweep, the default engine, fuel law d, wave drag on; no ECON rows without `cost_index`).
`load_spec` checks the whole spec before anything is computed and raises `SpecError` (a
ValueError) with one message naming the file, the key, the value and what is allowed.
"""

import difflib
import fnmatch
import hashlib
import json
import math
import re
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from mrc_core.aircraft import Aircraft, load_aircraft
from mrc_core.cruise import COST_INDEX_MAX, COST_INDEX_UNITS, conditions
from mrc_core.fuel import FUEL_LAWS
from mrc_core.thrust import RATINGS
from mrc_core.validation import check_range

from .schemas import (
    ALL_OUTPUTS,
    AXIS_ORDER,
    ECON_COLUMNS,
    FIXED_COLUMNS,
    INPUT_COLUMNS,
    NUMERIC_AXES,
    OUTPUT_COLUMNS,
)

TOP_KEYS = ("aircraft", "description", "axes", "fixed", "columns", "chunk_size")
# the input columns that a spec may vary (all but point_id and the fixed inputs), plus the CI
AXIS_KEYS = tuple(c for c in INPUT_COLUMNS if c not in ("point_id", *FIXED_COLUMNS)) + (
    "cost_index",
)
FIXED_INPUT_KEYS = FIXED_COLUMNS
FIXED_KEYS = FIXED_INPUT_KEYS + ("cost_index_unit", "rating")
RANGE_KEYS = ("start", "stop", "step")
MAX_AXIS_LENGTH = 10_000_000
MAX_CHUNK_SIZE = 10_000_000
DEFAULT_ALTITUDE_FT = 33000.0
BPR_TOLERANCE = 1e-9


class SpecError(ValueError):
    """A spec that cannot be run; the message names the file, the key and the problem."""


def did_you_mean(key: str, options) -> str:
    match = difflib.get_close_matches(key, list(options), n=1, cutoff=0.6)
    return f" (did you mean {match[0]!r}?)" if match else ""


@dataclass(frozen=True)
class Spec:
    """A validated study: resolved axis values (engines by name), fixed inputs and outputs."""

    source: str
    aircraft_ref: str
    aircraft: Aircraft
    description: str
    axes: dict  # AXIS_ORDER name → tuple of values
    engine_source: str  # "engine", "bpr" or "default"
    cost_index: tuple
    cost_index_unit: str
    fixed: dict  # FIXED_INPUT_KEYS → value (engines_operating None = all of the engine's)
    columns: tuple  # selected outputs, in ALL_OUTPUTS order
    chunk_size: int | None = None
    raw: dict = field(default_factory=dict, compare=False)
    rating: str = "mct"  # the thrust rating of thrust available and max level (eq 24)

    def axis_values(self, name: str) -> tuple:
        return self.axes[name]

    @property
    def shape(self) -> tuple:
        """Axis lengths in factorial order (AXIS_ORDER)."""
        return tuple(len(self.axes[name]) for name in AXIS_ORDER)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    @property
    def n_econ_rows(self) -> int:
        return self.n_points * len(self.cost_index) if self.econ_columns else 0

    @property
    def point_columns(self) -> tuple:
        return tuple(c for c in self.columns if c in OUTPUT_COLUMNS)

    @property
    def econ_columns(self) -> tuple:
        if not self.cost_index:
            return ()
        return tuple(c for c in self.columns if c in ECON_COLUMNS)

    def bpr(self, engine: str) -> float:
        return float(self.aircraft.engine(engine).bpr)

    def fixed_value(self, name: str, engine: str):
        value = self.fixed[name]
        if name == "engines_operating" and value is None:
            return int(self.aircraft.engine(engine).count)
        return value

    def canonical(self) -> dict:
        """Everything that decides the dataset's content (what the hash covers)."""
        aircraft = asdict(self.aircraft)
        return {
            "aircraft": aircraft,
            "axes": {name: list(self.axes[name]) for name in AXIS_ORDER},
            "cost_index": list(self.cost_index),
            "cost_index_unit": self.cost_index_unit,
            "fixed": dict(self.fixed),
            "columns": list(self.columns),
            # left out at its default, so that datasets written before the key existed keep
            # their hash (and can be resumed)
            **({"rating": self.rating} if self.rating != "mct" else {}),
        }

    @property
    def hash(self) -> str:
        text = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def summary(self) -> dict:
        """The spec as written plus its resolved axes (for manifest.json)."""
        return {
            "source": self.source,
            "aircraft": self.aircraft_ref,
            "description": self.description,
            "as_written": self.raw,
            "resolved": {
                "axes": {name: list(self.axes[name]) for name in AXIS_ORDER},
                "engine_source": self.engine_source,
                "cost_index": list(self.cost_index),
                "cost_index_unit": self.cost_index_unit,
                "rating": self.rating,
                "fixed": dict(self.fixed),
                "columns": list(self.columns),
            },
        }


def _lower(value):
    """Choices ignore case, as on the command line ("TOGA", "Airbus"); other values as given."""
    return value.lower() if isinstance(value, str) else value


def load_spec(path) -> Spec:
    """Read and validate a spec file (SpecError on any problem, before anything is computed)."""
    path = Path(path)
    try:
        with path.open("rb") as handle:
            data = tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise SpecError(f"{path}: not valid TOML ({error})") from None
    except UnicodeDecodeError as error:
        raise SpecError(f"{path}: not UTF-8 text, as TOML must be ({error.reason})") from None
    except OSError as error:
        raise SpecError(f"spec {str(path)!r} cannot be read ({error.strerror})") from None
    return spec_from_dict(data, source=str(path), base_dir=path.parent)


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _range_values(src: str, where: str, table: dict) -> list:
    for key in table:
        if key not in RANGE_KEYS:
            raise SpecError(
                f"{src}: unknown key {key!r} in the range {where}{did_you_mean(key, RANGE_KEYS)}; "
                "a range is {start, stop, step}"
            )
    missing = [k for k in RANGE_KEYS if k not in table]
    if missing:
        raise SpecError(
            f"{src}: the range {where} needs start, stop and step (missing {missing[0]})"
        )
    start, stop, step = (table[k] for k in RANGE_KEYS)
    for key, value in zip(RANGE_KEYS, (start, stop, step), strict=True):
        if not _is_number(value) or not math.isfinite(value):
            raise SpecError(f"{src}: {where}.{key} = {value!r} must be a finite number")
    if step <= 0:
        raise SpecError(f"{src}: {where}.step = {step:g} must be positive")
    if stop < start:
        raise SpecError(
            f"{src}: the range {where} is reversed (start = {start:g} > stop = {stop:g}); "
            "ranges run upward with step > 0 (list the values for another order)"
        )
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > MAX_AXIS_LENGTH:
        raise SpecError(
            f"{src}: the range {where} has {count:,} values, more than {MAX_AXIS_LENGTH:,} per axis"
        )
    return [float(f"{start + i * step:.12g}") for i in range(count)]


def _axis_values(src: str, name: str, value, table: str = "axes") -> list:
    where = f"{table}.{name}"
    if isinstance(value, dict):
        if name in ("engine", "fuel_law", "wave_drag"):
            raise SpecError(f"{src}: {where} must be a list of values, not a range")
        values = _range_values(src, where, value)
    elif isinstance(value, list):
        values = value
    else:
        values = [value]
    if not values:
        raise SpecError(f"{src}: {where} is empty; give at least one value or leave the axis out")
    for item in values:
        if name in ("engine", "fuel_law"):
            ok = isinstance(item, str)
            kind = "a name (string)"
        elif name == "wave_drag":
            ok = isinstance(item, bool)
            kind = "true or false"
        else:
            ok = _is_number(item)
            kind = "a number"
        if not ok:
            raise SpecError(f"{src}: {where} value {item!r} must be {kind}")
    if name in ("engine", "fuel_law"):
        values = [v.lower() for v in values]
    elif name != "wave_drag":
        values = [float(v) for v in values]
    seen = set()
    for item in values:
        if item in seen:
            shown = f"{item:g}" if isinstance(item, float) else repr(item)
            raise SpecError(f"{src}: {where} lists {shown} more than once")
        seen.add(item)
    return values


def _check_table(src: str, name: str, table, keys) -> dict:
    if not isinstance(table, dict):
        raise SpecError(f"{src}: {name} must be a table ([{name}])")
    for key in table:
        if key not in keys and name == "spec":
            where = "[axes]" if key in AXIS_KEYS else "[fixed]" if key in FIXED_KEYS else None
            hint = f" (put it under {where})" if where else did_you_mean(key, keys)
            raise SpecError(
                f"{src}: unknown top-level key {key!r}{hint}; valid keys: {', '.join(keys)}"
            )
        if key not in keys:
            hint = did_you_mean(key, keys)
            raise SpecError(f"{src}: unknown key {name}.{key}{hint}; valid keys: {', '.join(keys)}")
    return table


def _locate(message: str, fields: dict) -> str:
    """The spec key a core validation message is about (`altitude_ft = …` → axes.altitude_ft)."""
    first = message.split(" ", 1)[0]
    return fields.get(first, "")


def _resolve_aircraft(src: str, ref, base_dir: Path | None) -> Aircraft:
    if not isinstance(ref, str):
        raise SpecError(f"{src}: aircraft = {ref!r} must be a built-in name or a .toml path")
    candidate = Path(ref)
    if base_dir is not None and not candidate.is_absolute() and (base_dir / candidate).exists():
        candidate = base_dir / candidate
        ref = str(candidate)
    try:
        return load_aircraft(ref)
    except ValueError as error:
        raise SpecError(f"{src}: aircraft: {error}") from None


def _select_columns(src: str, columns, has_ci: bool) -> tuple:
    if columns is None:
        return ALL_OUTPUTS if has_ci else OUTPUT_COLUMNS
    if not isinstance(columns, list) or not all(isinstance(c, str) for c in columns):
        raise SpecError(f"{src}: columns must be a list of output column names")
    if not columns:
        raise SpecError(f"{src}: columns is empty; leave it out to keep every output")
    chosen = set()
    for pattern in columns:
        if pattern in INPUT_COLUMNS:
            continue  # inputs are always kept
        matched = fnmatch.filter(ALL_OUTPUTS, pattern)
        if not matched:
            hint = did_you_mean(pattern, ALL_OUTPUTS)
            raise SpecError(
                f"{src}: columns entry {pattern!r} matches no output column{hint}; outputs are "
                "mrc_<field>, lrc_<field>, max_level_<field> and econ_<field> "
                "for the fields of `mrc point --json`"
            )
        if not has_ci and all(m in ECON_COLUMNS for m in matched):
            raise SpecError(f"{src}: columns entry {pattern!r} needs a cost_index axis")
        chosen.update(matched)
    return tuple(c for c in ALL_OUTPUTS if c in chosen and (has_ci or c not in ECON_COLUMNS))


def spec_from_dict(data: dict, source: str = "<spec>", base_dir=None) -> Spec:
    """Validate a parsed spec (the TOML's top-level table)."""
    src = source
    _check_table(src, "spec", data, TOP_KEYS)
    for key in data:
        if key not in TOP_KEYS:  # pragma: no cover - _check_table raised already
            raise SpecError(f"{src}: unknown key {key!r}{did_you_mean(key, TOP_KEYS)}")
    aircraft_ref = data.get("aircraft", "reference")
    aircraft = _resolve_aircraft(src, aircraft_ref, Path(base_dir) if base_dir else None)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise SpecError(f"{src}: description must be a string")
    axes_in = dict(_check_table(src, "axes", data.get("axes", {}), AXIS_KEYS))
    fixed_in = dict(_check_table(src, "fixed", data.get("fixed", {}), FIXED_KEYS + AXIS_KEYS))
    from_fixed = {key for key in fixed_in if key in AXIS_KEYS}
    for key in list(fixed_in):
        if key in AXIS_KEYS:
            if key in axes_in:
                raise SpecError(f"{src}: {key} is given both in [axes] and in [fixed]")
            if isinstance(fixed_in[key], list | dict):
                raise SpecError(f"{src}: fixed.{key} must be a single value (make it an axis)")
            axes_in[key] = [fixed_in.pop(key)]
    if "engine" in axes_in and "bpr" in axes_in:
        raise SpecError(f"{src}: give either axes.engine (names) or axes.bpr (values), not both")

    values = {
        name: _axis_values(src, name, axes_in[name], "fixed" if name in from_fixed else "axes")
        for name in axes_in
    }

    # engines: names of the airplane's engines, or BPR values resolved against its engine table
    table = ", ".join(f"{e.name} (bpr {e.bpr:g})" for e in aircraft.engines.values())
    if "bpr" in values:
        engine_source = "bpr"
        engines = []
        for bpr in values.pop("bpr"):
            hits = [
                e.name
                for e in aircraft.engines.values()
                if abs(e.bpr - bpr) <= BPR_TOLERANCE * max(1.0, abs(bpr))
            ]
            if not hits:
                raise SpecError(
                    f"{src}: axes.bpr = {bpr:g} matches no engine of airplane {aircraft.name!r}: "
                    f"{table}; add an engine with that bpr to the airplane file"
                )
            if len(hits) > 1:
                raise SpecError(
                    f"{src}: axes.bpr = {bpr:g} matches several engines ({', '.join(hits)}); "
                    "name them in axes.engine instead"
                )
            engines.append(hits[0])
        if len(set(engines)) != len(engines):
            raise SpecError(f"{src}: axes.bpr values resolve to the same engine twice")
        values["engine"] = engines
    elif "engine" in values:
        engine_source = "engine"
        for name in values["engine"]:
            if name not in aircraft.engines:
                raise SpecError(
                    f"{src}: axes.engine = {name!r} is not an engine of airplane "
                    f"{aircraft.name!r}{did_you_mean(name, aircraft.engines)}; its engines: {table}"
                )
    else:
        engine_source = "default"
        values["engine"] = [aircraft.default_engine]
    for name in values["engine"]:
        if not re.fullmatch(r"[a-z0-9][a-z0-9_.+-]*", name):
            raise SpecError(
                f"{src}: engine name {name!r} cannot be a partition directory (engine={name}/); "
                "use letters, digits, '_', '.', '+' or '-'"
            )
    for name in values.get("fuel_law", []):
        if name not in FUEL_LAWS:
            raise SpecError(
                f"{src}: axes.fuel_law = {name!r} is not one of: {', '.join(FUEL_LAWS)} (eq 25)"
            )

    # cost index
    cost_index = values.pop("cost_index", [])
    if cost_index:
        try:
            check_range("cost_index", np.array(cost_index), 0.0, COST_INDEX_MAX)
        except ValueError as error:
            raise SpecError(f"{src}: axes.{error}") from None
    unit = _lower(fixed_in.pop("cost_index_unit", "boeing"))
    if unit not in COST_INDEX_UNITS:
        raise SpecError(
            f"{src}: fixed.cost_index_unit = {unit!r} is not one of: {', '.join(COST_INDEX_UNITS)}"
        )
    rating = _lower(fixed_in.pop("rating", "mct"))
    if rating not in RATINGS:
        raise SpecError(
            f"{src}: fixed.rating = {rating!r} is not one of: {', '.join(sorted(RATINGS))}"
        )

    # fixed inputs
    fixed = {}
    for key in FIXED_INPUT_KEYS:
        value = fixed_in.get(key)
        if value is None:
            continue
        if key == "engines_operating":
            if isinstance(value, bool) or not isinstance(value, int):
                raise SpecError(
                    f"{src}: fixed.engines_operating = {value!r} must be a whole number"
                )
        elif not _is_number(value):
            raise SpecError(f"{src}: fixed.{key} = {value!r} must be a number")
    defaults = {
        "isa_dev_c": 0.0,
        "reserve_fraction": 0.10,
        "fuel_lb": aircraft.fuel_capacity_lb,
        "korn_technology_factor": aircraft.korn_technology_factor,
        "thickness_ratio": aircraft.thickness_ratio,
        "engines_operating": None,
    }
    for key, default in defaults.items():
        value = fixed_in.get(key, default)
        fixed[key] = value if key == "engines_operating" or value is None else float(value)

    axes = {
        "engine": tuple(values["engine"]),
        "fuel_law": tuple(values.get("fuel_law", ["d"])),
        "wave_drag": tuple(values.get("wave_drag", [True])),
        "sweep_deg": tuple(values.get("sweep_deg", [float(aircraft.sweep_deg)])),
        "wing_area_ft2": tuple(values.get("wing_area_ft2", [float(aircraft.area_ft2)])),
        "weight_lb": tuple(values.get("weight_lb", [float(aircraft.mtow_lb)])),
        "altitude_ft": tuple(values.get("altitude_ft", [DEFAULT_ALTITUDE_FT])),
    }

    # every value against the model's valid ranges, via the core's own checks
    where = {name: f"{'fixed' if name in from_fixed else 'axes'}.{name}" for name in NUMERIC_AXES}
    where.update({name: f"fixed.{name}" for name in FIXED_INPUT_KEYS})
    inputs = {k: v for k, v in fixed.items() if v is not None}
    checks = [({}, "fixed")]
    checks += [({name: np.array(axes[name])}, where[name]) for name in NUMERIC_AXES]
    for overrides, default_where in checks:
        for engine in axes["engine"]:
            for law in axes["fuel_law"]:
                try:
                    conditions(
                        aircraft,
                        engine,
                        fuel_law=law,
                        wave_drag=bool(axes["wave_drag"][0]),
                        **{**inputs, **overrides},
                    )
                except ValueError as error:
                    message = str(error)
                    key = _locate(message, where) or default_where
                    if key.startswith("fixed.") and key[6:] not in fixed_in:
                        # a default of the airplane, in conflict with the axis being checked
                        key = (
                            default_where
                            if default_where != "fixed"
                            else f"the airplane's {key[6:]}"
                        )
                    raise SpecError(f"{src}: {key}: {message} (engine {engine})") from None

    columns = _select_columns(src, data.get("columns"), bool(cost_index))
    chunk_size = data.get("chunk_size")
    if chunk_size is not None:
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int):
            raise SpecError(f"{src}: chunk_size = {chunk_size!r} must be a whole number")
        if not 1 <= chunk_size <= MAX_CHUNK_SIZE:
            raise SpecError(
                f"{src}: chunk_size = {chunk_size} is outside the valid range "
                f"[1, {MAX_CHUNK_SIZE:,}]"
            )
    return Spec(
        source=src,
        aircraft_ref=str(aircraft_ref),
        aircraft=aircraft,
        description=description,
        axes=axes,
        engine_source=engine_source,
        cost_index=tuple(float(c) for c in cost_index),
        cost_index_unit=unit,
        fixed=fixed,
        columns=columns,
        chunk_size=chunk_size,
        raw=data,
        rating=rating,
    )


# Bytes per value on disk, from the snappy parquet `mrc sweep` writes (measured with every output
# column: 469, 716 and 1,554 B per point with 1, 3 and 10 cost indices; this estimate gives 494,
# 744 and 1,619): float outputs barely compress, inputs and flags are mostly runs.
BYTES_PER_FLOAT_OUTPUT = 7.5
BYTES_PER_OTHER_OUTPUT = 0.5
BYTES_PER_INPUT_ROW = 3.0


def estimate_bytes(spec: Spec) -> int:
    """Estimated size on disk of the whole dataset (points + econ)."""

    def per_row(columns):
        total = 0.0
        for column in columns:
            name = column.split("_", 1)[1] if not column.startswith("max_level_") else column[10:]
            floats = name not in ("thrust_feasible", "above_mmo", "converged", "iterations")
            total += BYTES_PER_FLOAT_OUTPUT if floats else BYTES_PER_OTHER_OUTPUT
        return total

    points = spec.n_points * (BYTES_PER_INPUT_ROW + per_row(spec.point_columns))
    econ = spec.n_econ_rows * (BYTES_PER_INPUT_ROW + per_row(spec.econ_columns))
    return int(points + econ)
