"""`mrc sweep`: run a factorial study chunk by chunk into a validated, resumable parquet dataset.

The study's design points are numbered in full-factorial order (`schemas.AXIS_ORDER`, engine and
fuel law outermost), so every chunk is a contiguous range of `point_id`s inside one
(engine, fuel_law) partition. A chunk is computed, checked against the pandera schemas (on data),
written to a hidden temporary file beside its final name and renamed into place: readers never see
a half-written part, and a part file that exists is complete. `manifest.json` records the spec,
its hash, the package version, row counts, timing and each chunk's status; a rerun with the same
spec skips the chunks whose part files are present and computes the rest.

Chunks run in-process, on a `dask.distributed` LocalCluster (`workers=N`) or on an existing
cluster (`scheduler=ADDRESS`). Workers write their own parts (DIR must be on a file system every
worker sees); only chunk numbers, paths and counts travel back to the driver.
"""

import fcntl
import gc
import json
import os
import re
import shutil
import sys
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import lru_cache
from importlib import metadata
from pathlib import Path

import numpy as np
import polars as pl

from mrc_core.atmosphere import Atmosphere, isa
from mrc_core.cruise import (
    build_model,
    conditions,
    cost_ratio,
    evaluate_at_mach,
    resolve_backend,
    solve_envelope,
    solve_speeds_many,
)
from mrc_core.drag import korn_constants
from mrc_core.solver import Root
from mrc_core.units import FT_TO_M

from . import schemas
from .schemas import AXIS_ORDER, FIXED_COLUMNS, INPUT_COLUMNS, PARTITION_KEYS
from .spec import Spec, SpecError, estimate_bytes, load_spec

FORMAT = "mrc-sweep"
FORMAT_VERSION = 1
DEFAULT_CHUNK_SIZE = 393_216  # the most points per chunk unless asked; fewer to fit the memory
# Memory of the chunks in flight (in-process: one computing while the previous one is written;
# with two Dask workers, one chunk each), per design point: BYTES_PER_HELD_VALUE times the
# values held per point, VALUES_HELD_PER_POINT (inputs, model terms, kernel rows) plus the kept
# output columns and cost indices × kept ECON columns. Fitted to peak RSS on 196,608-point
# chunks with 3 cost indices, in-process, ≈ 0.35 GB of interpreter and libraries aside:
# 1.11 GB with every column (60 + 3 × 20 values), 0.55 GB keeping four (3 + 3 × 1); it
# overestimates the 1.63 GB measured with 10 cost indices. Chunks are DEFAULT_CHUNK_SIZE points
# or fewer, to keep that part within MEMORY_PER_CHUNK (every column, 3 cost indices: ≈ 197,000
# points), so peak RSS stays under 2 GB either way (two workers add ≈ 0.6 GB).
BYTES_PER_HELD_VALUE = 26
VALUES_HELD_PER_POINT = 36
MEMORY_PER_CHUNK = 800_000_000
MANIFEST = "manifest.json"
LOCK = ".mrc-sweep.lock"  # held (flock) by the running driver; ignored when DIR is checked
POINTS_DIR = "points"
ECON_DIR = "econ"
# the manifest's per-chunk status is rewritten at most this often during a run (resuming relies
# on the part files, not on it): replacing it frees the old file's blocks, which on a file
# system mounted with `discard` waits for the disk (≈ 45 ms here, on the thread that solves)
MANIFEST_INTERVAL_S = 5.0
TMP_PATTERN = re.compile(r"^\.part-\d+\.parquet\.[0-9a-f-]+\.tmp$")
PART_PATTERN = re.compile(r"^part-(\d+)\.parquet$")
# snappy: ~45 % less CPU than zstd level 1 for ~10 % more bytes (the write is the costliest step)
PARQUET_COMPRESSION = "snappy"


class SweepError(ValueError):
    """A sweep that cannot start or continue (bad DIR, spec mismatch, too large, …)."""


def package_version() -> str:
    try:
        return metadata.version("mrc")
    except metadata.PackageNotFoundError:  # pragma: no cover - editable installs have metadata
        from mrc_core import __version__

        return __version__


@dataclass(frozen=True)
class Chunk:
    index: int
    engine: str
    fuel_law: str
    group: int
    start: int  # first point_id
    stop: int  # one past the last point_id

    @property
    def rows(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True)
class Plan:
    """A spec cut into chunks, with where each chunk's part files go."""

    spec: Spec
    out: str
    chunk_size: int
    backend: str

    @property
    def group_size(self) -> int:
        return int(np.prod(self.spec.shape[2:]))

    @property
    def chunks(self) -> list[Chunk]:
        return _chunks(
            self.spec.axes["engine"],
            self.spec.axes["fuel_law"],
            len(self.spec.axes["wave_drag"]),
            self.group_size,
            self.chunk_size,
        )

    @property
    def width(self) -> int:
        return max(6, len(str(max(len(self.chunks) - 1, 0))))

    def relative_path(self, table: str, chunk: Chunk) -> str:
        return (
            f"{table}/engine={chunk.engine}/fuel_law={chunk.fuel_law}/"
            f"part-{chunk.index:0{self.width}d}.parquet"
        )

    @property
    def has_econ(self) -> bool:
        return bool(self.spec.econ_columns)


@lru_cache(maxsize=8)
def _chunks(engines, laws, n_wave, group_size, chunk_size) -> list[Chunk]:
    """Contiguous point-id ranges; a chunk never spans two partitions nor both drag models
    (wave_drag is the next axis, so each chunk solves with one wave-drag setting)."""
    chunks = []
    group = 0
    block = group_size // n_wave
    for engine in engines:
        for law in laws:
            for w in range(n_wave):
                base = group * group_size + w * block
                for start in range(0, block, chunk_size):
                    stop = min(start + chunk_size, block)
                    chunks.append(Chunk(len(chunks), engine, law, group, base + start, base + stop))
            group += 1
    return chunks


# ---------------------------------------------------------------------------------------------
# computing one chunk


def _float_series(name: str, values) -> pl.Series:
    """A float64 column, null where the solver gave NaN (a point that did not converge)."""
    return pl.Series(name, np.ascontiguousarray(values, dtype=np.float64), nan_to_null=True)


def _output_series(column: str, values) -> pl.Series:
    if schemas.output_dtype(column) is pl.Float64:
        return _float_series(column, values)
    return pl.Series(column, np.ascontiguousarray(values))


def _constant(name: str, value, n: int, dtype) -> pl.Series:
    return pl.repeat(value, n, dtype=dtype, eager=True).alias(name)


def _input_frame(plan: Plan, chunk: Chunk, ids, axes, fixed) -> list[pl.Series]:
    n = chunk.rows
    series = [pl.Series("point_id", ids)]
    series += [pl.Series(name, axes[name].astype(np.float64)) for name in schemas.NUMERIC_AXES]
    series += [
        _constant("engine", chunk.engine, n, pl.String),
        _constant("bpr", float(plan.spec.bpr(chunk.engine)), n, pl.Float64),
        _constant("fuel_law", chunk.fuel_law, n, pl.String),
        pl.Series("wave_drag", axes["wave_drag"]),
    ]
    for name in FIXED_COLUMNS:
        dtype = pl.Int64 if name == "engines_operating" else pl.Float64
        series.append(_constant(name, fixed[name], n, dtype))
    return series


@dataclass
class SolvedChunk:
    """One chunk's inputs and output fields (numpy arrays), before they become tables."""

    ids: np.ndarray
    axes: dict
    fixed: dict
    point_fields: dict  # MRC/LRC/max-level → {field: values} for the kept columns
    econ_fields: dict  # {field: (points, cost indices) values} for the kept ECON columns


def solve_chunk(plan: Plan, chunk: Chunk) -> SolvedChunk:
    """The chunk's model, its MRC/LRC/ECON (and max-level) solves and the kept output fields.
    Only the output columns the spec keeps are evaluated."""
    spec = plan.spec
    ids = np.arange(chunk.start, chunk.stop, dtype=np.int64)
    inner = AXIS_ORDER[2:]
    index = _axis_positions(chunk.start - chunk.group * plan.group_size, chunk.rows, spec.shape[2:])
    position = dict(zip(inner, index, strict=True))  # each point's index on each axis
    axes = {name: np.asarray(spec.axes[name])[i] for name, i in position.items()}
    axes["wave_drag"] = axes["wave_drag"].astype(bool)
    fixed = {name: spec.fixed_value(name, chunk.engine) for name in FIXED_COLUMNS}
    cond = conditions(
        spec.aircraft,
        chunk.engine,
        fuel_law=chunk.fuel_law,
        altitude_ft=axes["altitude_ft"],
        weight_lb=axes["weight_lb"],
        wing_area_ft2=axes["wing_area_ft2"],
        sweep_deg=axes["sweep_deg"],
        wave_drag=bool(axes["wave_drag"][0]),  # one drag model per chunk (see _chunks)
        rating=spec.rating,
        **fixed,
    )
    gathered = _gathered_constants(spec, cond, position["altitude_ft"], position["sweep_deg"])
    model = build_model(cond, *gathered)
    backend = resolve_backend(plan.backend)
    wanted = _wanted_columns(spec)
    ratios = [cost_ratio(model, ci, spec.cost_index_unit) for ci in spec.cost_index]
    # MRC, LRC and ECON at every cost index in one pass
    roots, econ_roots = solve_speeds_many(
        model, ratios if plan.has_econ else [], backend, bool(wanted["lrc"])
    )
    if wanted["max_level"]:
        roots["max_level"] = solve_envelope(model, backend)["max_level"]
    points = [pt for pt, cols in wanted.items() if cols]
    jobs = [(roots[pt], [schemas.field_of(c) for c in wanted[pt]]) for pt in points]
    values = _evaluate_jobs(model, jobs, backend)
    econ_fields = {}
    if econ_roots and spec.econ_columns:  # one row per point and cost index, point-major
        stacked = _stacked_roots(econ_roots, axis=1)
        econ_names = [schemas.field_of(c) for c in spec.econ_columns]
        econ_fields = evaluate_at_mach(model, stacked.mach, stacked, econ_names, backend, True)
    return SolvedChunk(ids, axes, fixed, dict(zip(points, values, strict=True)), econ_fields)


def _axis_positions(start: int, n: int, shape) -> tuple[np.ndarray, ...]:
    """`np.unravel_index(np.arange(start, start + n), shape)` at a fraction of its cost: on a
    contiguous range of the factorial order each axis index is a run of equal values per step
    of the slower axes (`np.repeat` of the runs), and the fastest axis cycles (`np.resize`)."""
    positions = []
    stride = 1
    for size in reversed(shape):
        if stride == 1:
            cycle = np.roll(np.arange(size, dtype=np.int64), -(start % size))
            positions.append(np.resize(cycle, n))
        else:
            first, last = start // stride, (start + n - 1) // stride
            lengths = np.full(last - first + 1, stride, dtype=np.int64)
            lengths[0] -= start - first * stride
            lengths[-1] -= (last + 1) * stride - (start + n)
            positions.append(np.repeat(np.arange(first, last + 1, dtype=np.int64) % size, lengths))
        stride *= size
    return tuple(positions[::-1])


def _wanted_columns(spec: Spec) -> dict[str, list[str]]:
    """The kept point output columns of each operating point (MRC, LRC, max-level)."""
    wanted = {pt: [] for pt in schemas.POINT_OUTPUTS}
    for column in spec.point_columns:
        pt = "max_level" if column.startswith("max_level_") else column.split("_", 1)[0]
        wanted[pt].append(column)
    return wanted


def chunk_tables(plan: Plan, chunk: Chunk, solved: SolvedChunk):
    """The points table (and the econ table, else None) of a solved chunk."""
    spec = plan.spec
    series = _input_frame(plan, chunk, solved.ids, solved.axes, solved.fixed)
    for pt, columns in _wanted_columns(spec).items():
        if columns:
            fields = solved.point_fields[pt]
            series += [_output_series(c, fields[schemas.field_of(c)]) for c in columns]
    points = pl.DataFrame(series)
    if not plan.has_econ:
        return points, None
    cis = spec.cost_index
    econ_series = [  # the partition keys are in the part's path only (see `schemas`)
        pl.Series("point_id", np.repeat(solved.ids, len(cis))),
        pl.Series("cost_index", np.tile(np.asarray(cis, dtype=np.float64), chunk.rows)),
    ]
    for column in spec.econ_columns:
        name = schemas.field_of(column)
        econ_series.append(_output_series(column, solved.econ_fields[name].reshape(-1)))
    return points, pl.DataFrame(econ_series)


def compute_chunk(plan: Plan, chunk: Chunk) -> tuple[pl.DataFrame, pl.DataFrame | None]:
    """The points table (and the econ table) of one chunk."""
    return chunk_tables(plan, chunk, solve_chunk(plan, chunk))


def _gathered_constants(spec: Spec, cond, altitude_index, sweep_index):
    """The ISA state and the Korn constants of a chunk's points (`build_model`'s costly
    transcendental terms), computed once per altitude and sweep value of the spec and gathered
    by the points' axis indices: the same numbers as per point, at a fraction of the cost."""
    altitude_m = np.asarray(spec.axes["altitude_ft"], dtype=np.float64) * FT_TO_M
    atm = isa(altitude_m, cond.isa_dev_k.flat[0])  # the ISA deviation is fixed in a spec
    atm = Atmosphere(**{name: np.asarray(v)[altitude_index] for name, v in vars(atm).items()})
    sweep_rad = np.radians(np.asarray(spec.axes["sweep_deg"], dtype=np.float64))
    tech, tc = cond.technology_factor.flat[0], cond.thickness_ratio.flat[0]
    korn = korn_constants(sweep_rad, tech, tc, cond.aircraft.korn_slope)
    return atm, tuple(np.asarray(v)[sweep_index] for v in korn)


def _stacked_roots(roots: list[Root], axis: int) -> Root:
    """The roots' Mach, flags and iterations, each stacked along a new `axis`."""
    return Root(*(np.stack([getattr(r, f) for r in roots], axis) for f in Root._fields))


def _evaluate_jobs(model, jobs, backend) -> list[dict]:
    """`evaluate_at_mach` for each (root, field names) job, in order. Jobs asking for the same
    fields are evaluated in one call on their stacked Mach numbers, so the per-condition
    terms (Korn, thrust lapse with altitude, ...) are computed once for all of them."""
    groups: dict[tuple, list[int]] = {}
    for j, (_, names) in enumerate(jobs):
        groups.setdefault(tuple(names), []).append(j)
    results: list = [None] * len(jobs)
    for names, members in groups.items():
        stacked = _stacked_roots([jobs[j][0] for j in members], axis=0)
        fields = evaluate_at_mach(model, stacked.mach, stacked, names, backend)
        for row, j in enumerate(members):
            results[j] = {name: value[row] for name, value in fields.items()}
    return results


_SCHEMAS: dict = {}


def _schemas(spec: Spec):
    """The spec's pandera schemas, built once per process (the chunk's two commit threads may
    both build them the first time: the same schemas, and each returns its own)."""
    key = spec.hash
    built = _SCHEMAS.get(key)
    if built is None:
        points = schemas.points_schema(spec.columns, spec)
        # an econ part without the partition keys (its chunk's points part has them)
        econ = schemas.econ_schema(spec.columns, spec).remove_columns(list(PARTITION_KEYS))
        built = {
            "points": (points, schemas.one_pass_schema(points)),
            "econ": (econ, schemas.one_pass_schema(econ, schemas.econ_rules(spec))),
        }
        _SCHEMAS.clear()
        _SCHEMAS[key] = built
    return built


def _validate(spec: Spec, table: pl.DataFrame, which: str) -> None:
    """The chunk's table against its pandera schema, data checks included (in one polars
    query: `schemas.one_pass_schema`; where that fails, the schema itself names the check)."""
    schema, fast = _schemas(spec)[which]
    import pandera.errors

    try:
        schemas.validate(table, schema, fast)
    except (pandera.errors.SchemaError, pandera.errors.SchemaErrors) as error:
        raise RuntimeError(f"{which} chunk failed schema {schema.name}: {error}") from None


def _write_temporary(table: pl.DataFrame, final: Path) -> Path:
    """`table` as parquet beside `final` under a hidden temporary name (readers skip it)."""
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".{final.name}.{os.getpid()}-{uuid.uuid4().hex[:12]}.tmp"
    try:
        # a file opened here, new and never truncated: polars opens a path twice with O_TRUNC,
        # and ext4 then allocates and starts writing the file's blocks in close() (its
        # replace-via-truncate safeguard, auto_da_alloc), which blocked the writer for seconds
        with open(tmp, "xb") as file:
            table.write_parquet(file, compression=PARQUET_COMPRESSION, row_group_size=1 << 20)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp


def _validated_temporary(spec: Spec, table: pl.DataFrame, which: str, final: Path) -> Path:
    _validate(spec, table, which)
    return _write_temporary(table, final)


def commit_chunk(plan: Plan, chunk: Chunk, points, econ, started: float) -> dict:
    """Validate one computed chunk and write it: the econ part on a second thread while the
    points part is validated and written, both under temporary names, then renamed, econ part
    first (a chunk counts as committed once its points part exists; its partition keys stay
    in the path, see `schemas`). A part that fails leaves neither behind."""
    out = Path(plan.out)
    finals = [out / plan.relative_path(POINTS_DIR, chunk)]
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="mrc-econ") as pool:
        econ_job = None
        if econ is not None:
            finals.insert(0, out / plan.relative_path(ECON_DIR, chunk))
            econ_job = pool.submit(_validated_temporary, plan.spec, econ, "econ", finals[0])
        temporaries = []
        try:
            temporaries.append(_validated_temporary(plan.spec, points, "points", finals[-1]))
            if econ_job is not None:
                temporaries.insert(0, econ_job.result())
        except BaseException:
            if econ_job is not None and econ_job.exception() is None:  # waits for the econ part
                econ_job.result().unlink(missing_ok=True)
            for tmp in temporaries:
                tmp.unlink(missing_ok=True)
            raise
    size = sum(t.stat().st_size for t in temporaries)
    for tmp, final in zip(temporaries, finals, strict=True):
        os.replace(tmp, final)
    return {
        "index": chunk.index,
        "rows": points.height,
        "econ_rows": 0 if econ is None else econ.height,
        "bytes": size,
        "seconds": round(time.perf_counter() - started, 4),
        "host": os.uname().nodename,
        "pid": os.getpid(),
    }


def commit_solved(plan: Plan, chunk: Chunk, solved: SolvedChunk, started: float) -> dict:
    """Build a solved chunk's tables, validate and write them (`commit_chunk`)."""
    points, econ = chunk_tables(plan, chunk, solved)
    return commit_chunk(plan, chunk, points, econ, started)


def run_chunk(plan: Plan, index: int, announce: bool = False) -> dict:
    """Compute, validate and commit one chunk (the unit of work on Dask workers). `announce`:
    say on this process's stderr when numba compiles (`mrc_core.cli.announce_compiles`): on a
    cold cache each worker compiles the kernels itself, minutes the driver cannot see."""
    if announce:
        from mrc_core.cli import announce_compiles

        announce_compiles()
    started = time.perf_counter()
    chunk = plan.chunks[index]
    return commit_solved(plan, chunk, solve_chunk(plan, chunk), started)


# ---------------------------------------------------------------------------------------------
# the output directory


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _write_json(path: Path, data: dict) -> None:
    tmp = path.parent / f".{path.name}.{os.getpid()}-{uuid.uuid4().hex[:12]}.tmp"
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, path)


def read_manifest(out) -> dict:
    """The manifest of a sweep DIR, or SweepError if DIR is not a readable sweep directory."""
    out = Path(out)
    path = out / MANIFEST
    if not path.exists():
        raise SweepError(f"{out} has no {MANIFEST}: it is not a sweep directory")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise SweepError(
            f"{path} is corrupted ({error}); refusing to touch {out} — "
            "move it away (a new sweep can also go to another --out)"
        ) from None
    required = ("format", "spec_hash", "layout", "chunks", "rows")
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise SweepError(f"{path} is not an `mrc sweep` manifest; refusing to touch {out}")
    missing = [k for k in required if k not in manifest]
    if missing:
        raise SweepError(f"{path} is corrupted (no {missing[0]!r}); refusing to touch {out}")
    return manifest


def _new_manifest(plan: Plan, estimate: int) -> dict:
    spec = plan.spec
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "spec_hash": spec.hash,
        "spec": spec.summary(),
        "package": {"name": "mrc", "version": package_version()},
        "layout": {
            "chunk_size": plan.chunk_size,
            "n_chunks": len(plan.chunks),
            "partition_keys": list(PARTITION_KEYS),
            "axis_order": list(AXIS_ORDER),
            "points_dir": POINTS_DIR,
            "econ_dir": ECON_DIR if plan.has_econ else None,
            "columns": list(INPUT_COLUMNS) + list(spec.point_columns),
            "econ_columns": list(schemas.ECON_KEYS) + list(spec.econ_columns)
            if plan.has_econ
            else [],
        },
        "rows": {"points": spec.n_points, "econ": spec.n_econ_rows},
        "estimated_bytes": estimate,
        "status": "running",
        "created": _now(),
        "timing": {"runs": [], "compute_seconds": 0.0},
        "chunks": [
            {
                "index": c.index,
                "engine": c.engine,
                "fuel_law": c.fuel_law,
                "point_id_start": c.start,
                "point_id_stop": c.stop,
                "rows": c.rows,
                "econ_rows": c.rows * len(spec.cost_index) if plan.has_econ else 0,
                "path": plan.relative_path(POINTS_DIR, c),
                "status": "pending",
            }
            for c in plan.chunks
        ],
    }


def _scan_parts(out: Path, plan: Plan) -> set[int]:
    """Indices of committed chunks; stale temporaries are removed, anything else is refused."""
    import pyarrow.parquet as pq  # here, not at the top: Dask workers never need it (≈ 0.17 s)

    expected = {}
    for chunk in plan.chunks:
        expected[plan.relative_path(POINTS_DIR, chunk)] = (chunk, "points")
        if plan.has_econ:
            expected[plan.relative_path(ECON_DIR, chunk)] = (chunk, "econ")
    found: dict[int, set] = {}
    for table in (POINTS_DIR, ECON_DIR):
        root = out / table
        if not root.exists():
            continue
        for path in sorted(root.rglob("*")):
            if path.is_dir():
                continue
            rel = path.relative_to(out).as_posix()
            if TMP_PATTERN.match(path.name):
                path.unlink()  # left by a killed run: never visible to readers, never complete
                continue
            if rel not in expected:
                raise SweepError(
                    f"{path} was not written by this sweep; refusing to touch {out} "
                    "(remove the file or choose another --out)"
                )
            chunk, which = expected[rel]
            want = chunk.rows * (len(plan.spec.cost_index) if which == "econ" else 1)
            try:
                rows = pq.read_metadata(path).num_rows
            except Exception as error:  # noqa: BLE001 - any unreadable part is corruption
                raise SweepError(
                    f"{path} is corrupted ({error}); refusing to continue — delete it to have "
                    "the chunk recomputed"
                ) from None
            if rows != want:
                raise SweepError(
                    f"{path} is corrupted: {rows} rows, expected {want}; refusing to continue — "
                    "delete it to have the chunk recomputed"
                )
            found.setdefault(chunk.index, set()).add(which)
    need = {"points", "econ"} if plan.has_econ else {"points"}
    return {i for i, kinds in found.items() if "points" in kinds and need <= kinds}


def _free_bytes(out: Path) -> int:
    probe = out
    while not probe.exists():
        probe = probe.parent
    return shutil.disk_usage(probe).free


def _check_is_directory(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out} exists and is not a directory")


def memory_per_point(spec: Spec) -> int:
    """Bytes of memory per design point of a chunk in flight (see BYTES_PER_HELD_VALUE)."""
    econ_values = len(spec.cost_index) * len(spec.econ_columns)
    held = VALUES_HELD_PER_POINT + len(spec.point_columns) + econ_values
    return BYTES_PER_HELD_VALUE * held


def prepare(spec: Spec, out, chunk_size=None, backend="auto", force=False):
    """Check DIR and the disk, create or reopen the manifest. Returns (plan, manifest, done)."""
    resolve_backend(backend)  # ValueError for an unknown backend
    out = Path(out).resolve()
    _check_is_directory(out)
    fresh = not out.exists() or not any(p.name != LOCK for p in out.iterdir())
    if fresh:
        size = chunk_size or spec.chunk_size or DEFAULT_CHUNK_SIZE
        manifest = None
    else:
        if not (out / MANIFEST).exists():
            raise SweepError(
                f"{out} is not empty and has no {MANIFEST}: it is not a sweep directory; "
                "refusing to overwrite it (choose another --out)"
            )
        manifest = read_manifest(out)
        if manifest["spec_hash"] != spec.hash:
            source = manifest.get("spec", {}).get("source", "another spec")
            raise SweepError(
                f"{out} holds a different study (spec hash {manifest['spec_hash'][:12]} from "
                f"{source}; this spec is {spec.hash[:12]}); refusing to mix them — "
                "choose another --out"
            )
        try:
            size = int(manifest["layout"]["chunk_size"])
        except (KeyError, TypeError, ValueError):
            raise SweepError(f"{out / MANIFEST} is corrupted (no layout.chunk_size)") from None
        asked = chunk_size or spec.chunk_size
        if asked and asked != size:
            raise SweepError(
                f"{out} was started with chunk size {size}; resume it with that chunk size "
                f"(or leave --chunk-size out), not {asked}"
            )
    per_point = memory_per_point(spec)
    largest = max(1, MEMORY_PER_CHUNK // per_point)
    if size > largest:
        if chunk_size or spec.chunk_size or not fresh:
            raise SweepError(
                f"chunk size {size:,} would need about {size * per_point / 1e9:.1f} GB of memory "
                f"per chunk; use at most {largest:,} points per chunk with "
                f"{len(spec.cost_index)} cost indices"
            )
        size = largest
    plan = Plan(spec, str(out), int(size), backend)
    if manifest is not None and len(manifest["chunks"]) != len(plan.chunks):
        raise SweepError(f"{out / MANIFEST} is corrupted (its chunk list does not match the spec)")
    done = set() if fresh else _scan_parts(out, plan)
    estimate = estimate_bytes(spec)
    remaining = int(estimate * (1.0 - len(done) / max(len(plan.chunks), 1)))
    free = _free_bytes(out)
    if remaining > free and not force:
        raise SweepError(
            f"the study has {spec.n_points:,} design points ({spec.n_econ_rows:,} ECON rows) and "
            f"needs about {remaining / 1e9:,.1f} GB, but only {free / 1e9:,.1f} GB is free at "
            f"{out}; shrink the axes, keep fewer `columns`, or pass --force"
        )
    if manifest is None:
        out.mkdir(parents=True, exist_ok=True)
        manifest = _new_manifest(plan, estimate)
    for entry in manifest["chunks"]:
        entry["status"] = "done" if entry["index"] in done else "pending"
    manifest["status"] = "complete" if len(done) == len(plan.chunks) else "running"
    _write_json(out / MANIFEST, manifest)
    return plan, manifest, done


# ---------------------------------------------------------------------------------------------
# running


class _Progress:
    """A rich progress bar (rows, rows/s, ETA) on a terminal; nothing otherwise."""

    def __init__(self, total: int, done: int, enabled: bool):
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            Progress,
            ProgressColumn,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )
        from rich.text import Text

        class RowsPerSecond(ProgressColumn):
            def render(self, task):
                speed = task.finished_speed or task.speed
                return Text("" if speed is None else f"{speed:,.0f} rows/s")

        self.bar = Progress(
            TextColumn("sweep"),
            BarColumn(),
            TextColumn("{task.completed:,}/{task.total:,} rows"),
            RowsPerSecond(),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self.bar.start()
        self.task = self.bar.add_task("sweep", total=total, completed=done)

    def advance(self, rows: int):
        if self.bar is not None:
            self.bar.advance(self.task, rows)

    def close(self):
        if self.bar is not None:
            self.bar.stop()


def _execute_in_process(plan: Plan, pending: list[int], on_done) -> None:
    """Chunks in order, solving chunk k+1 while a second thread builds the tables of chunk k,
    validates and writes them (the kernels, numpy, polars and the parquet writer release the
    GIL; the split balances the two threads' work); at most one solved chunk waits to be
    written, so memory stays bounded by two chunks."""
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="mrc-commit") as writer:
        waiting = None
        for index in pending:
            started = time.perf_counter()
            chunk = plan.chunks[index]
            solved = solve_chunk(plan, chunk)
            if waiting is not None:
                on_done(waiting.result())
            waiting = writer.submit(commit_solved, plan, chunk, solved, started)
            del solved
        if waiting is not None:
            on_done(waiting.result())


@contextmanager
def _dask_client(workers=None, scheduler=None):
    """A Client of the cluster at `scheduler`, or of a LocalCluster of `workers` processes
    (forked from `workers.start_worker_server`'s preloaded server where the platform allows)."""
    import dask
    from distributed import Client, LocalCluster

    from .workers import start_worker_server, worker_env

    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as error:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler} ({error})") from None
        with client:
            yield client
        return
    method = start_worker_server(workers)
    with (
        dask.config.set({"distributed.worker.multiprocessing-method": method}),
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
            env=worker_env(workers),
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def _execute_dask(
    plan: Plan, pending: list[int], on_done, workers=None, scheduler=None, announce=False
) -> None:
    from distributed import as_completed

    with _dask_client(workers, scheduler) as client:
        prefix = f"mrc-chunk-{plan.spec.hash[:12]}-{uuid.uuid4().hex[:6]}"
        futures = [
            client.submit(run_chunk, plan, i, announce, key=f"{prefix}-{i}", pure=False, retries=2)
            for i in pending
        ]
        for future in as_completed(futures):
            on_done(future.result())
            future.release()


def run_sweep(
    spec,
    out,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    chunk_size: int | None = None,
    backend: str = "auto",
    force: bool = False,
    quiet: bool = True,
    progress: bool | None = None,
) -> dict:
    """Run (or resume) a study; returns the final manifest."""
    if not isinstance(spec, Spec):
        spec = load_spec(spec)
    if workers is not None and scheduler:
        raise SweepError("give either --workers or --scheduler, not both")
    if workers is not None and not 1 <= workers <= 1024:
        raise SweepError(f"--workers = {workers} is outside the valid range [1, 1024]")
    if chunk_size is not None and not 1 <= chunk_size <= 10_000_000:
        raise SweepError(f"--chunk-size = {chunk_size} is outside the valid range [1, 10,000,000]")
    with _exclusive(Path(out)):
        plan, manifest, done = prepare(spec, out, chunk_size, backend, force)
        return _run(plan, manifest, done, workers, scheduler, backend, quiet, progress)


@contextmanager
def _exclusive(out: Path):
    """Hold an exclusive lock on DIR for the whole run, so that a second `mrc sweep` on the same
    DIR is refused instead of racing the first. The OS drops the lock when the process dies, so
    a killed run can be resumed at once."""
    _check_is_directory(out)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    handle = open(out / LOCK, "a")  # held open (and locked) for the run
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        raise SweepError(
            f"another mrc sweep is running on {out}; wait for it to finish or choose another --out"
        ) from None
    try:
        yield
    finally:
        handle.close()
        if created and [p.name for p in out.iterdir()] == [LOCK]:  # refused before any output
            shutil.rmtree(out)


def _run(plan: Plan, manifest, done, workers, scheduler, backend, quiet, progress) -> dict:
    spec, out = plan.spec, Path(plan.out)
    pending = [c.index for c in plan.chunks if c.index not in done]
    mode = (
        f"scheduler {scheduler}"
        if scheduler
        else (f"LocalCluster {workers} workers" if workers else "in-process")
    )
    run = {
        "started": _now(),
        "mode": mode,
        "backend": resolve_backend(backend),
        "chunks_skipped": len(done),
        "chunks_run": 0,
        "rows_run": 0,
    }
    manifest["timing"]["runs"].append(run)
    if progress is None:
        progress = not quiet and sys.stderr.isatty()
    rows_done = sum(plan.chunks[i].rows for i in done)
    bar = _Progress(spec.n_points, rows_done, progress)
    if not quiet and not progress:
        print(
            f"sweep: {spec.n_points:,} points in {len(plan.chunks)} chunks, "
            f"{len(done)} already done, {mode}",
            file=sys.stderr,
        )
    started = time.perf_counter()
    last_flush = [time.perf_counter()]
    by_index = {entry["index"]: entry for entry in manifest["chunks"]}

    def on_done(result: dict) -> None:
        entry = by_index[result["index"]]
        entry.update(
            status="done",
            seconds=result["seconds"],
            bytes=result["bytes"],
            host=result["host"],
        )
        manifest["timing"]["compute_seconds"] = round(
            manifest["timing"]["compute_seconds"] + result["seconds"], 4
        )
        run["chunks_run"] += 1
        run["rows_run"] += result["rows"]
        bar.advance(result["rows"])
        if time.perf_counter() - last_flush[0] >= MANIFEST_INTERVAL_S:
            run["seconds"] = round(time.perf_counter() - started, 3)
            _write_json(out / MANIFEST, manifest)
            last_flush[0] = time.perf_counter()

    # the objects alive now (imported libraries, ...) are left out of the collector's passes
    # during the run, and handed back to it afterwards
    gc.freeze()
    try:
        if pending and (workers or scheduler):
            _execute_dask(plan, pending, on_done, workers, scheduler, announce=not quiet)
        elif pending:
            _execute_in_process(plan, pending, on_done)
    finally:
        gc.unfreeze()
        bar.close()
        run["finished"] = _now()
        run["seconds"] = round(time.perf_counter() - started, 3)
        committed = _scan_parts(out, plan)
        for entry in manifest["chunks"]:
            if entry["index"] in committed:
                entry["status"] = "done"
        complete = len(committed) == len(plan.chunks)
        manifest["status"] = "complete" if complete else "running"
        manifest["rows"]["points_written"] = sum(plan.chunks[i].rows for i in committed)
        manifest["rows"]["econ_written"] = sum(by_index[i]["econ_rows"] for i in committed)
        if complete:
            manifest["bytes_on_disk"] = dataset_bytes(out)
        run["points_per_s"] = round(run["rows_run"] / run["seconds"], 1) if run["seconds"] else None
        _write_json(out / MANIFEST, manifest)
    if not quiet:
        print(
            f"sweep: {run['rows_run']:,} points in {run['seconds']:.1f} s "
            f"({_rate(run['points_per_s'])} points/s), {spec.n_points:,} in {out}",
            file=sys.stderr,
        )
    return manifest


def _rate(per_s) -> str:
    """A rate for the summary line: whole numbers with separators, three significant digits
    below 100 (a tiny study that spent its time compiling runs at a fraction of a point/s)."""
    if not per_s:
        return "0"
    return f"{per_s:,.0f}" if per_s >= 100 else f"{per_s:.3g}"


def dataset_bytes(out) -> int:
    out = Path(out)
    return sum(
        p.stat().st_size for d in (POINTS_DIR, ECON_DIR) for p in (out / d).rglob("*.parquet")
    )


__all__ = [
    "Plan",
    "SpecError",
    "SweepError",
    "compute_chunk",
    "prepare",
    "read_manifest",
    "run_sweep",
]
