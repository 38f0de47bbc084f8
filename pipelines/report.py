"""Cruise tables, altair charts and self-contained HTML reports.

One place for what the explorer (`notebooks/explorer.py`), the sweep browser
(`notebooks/sweeps.py`) and `mrc report` show, so the three agree to the digit:

- `compute_view(inputs)` solves one condition (with and without wave drag, the user's cost
  indices, an M_ECON-vs-CI curve, a 200-point Mach curve and a Table-4-style fuel-law
  comparison) and returns polars tables; `cruise_specs(view)` the Vega-Lite charts.
- `html_table` / `text_table` render a table (non-converged values as "—"); every HTML cell
  carries `data-field` and the full-precision `data-value`.
- `point_report` / `sweep_report` write one HTML file with the charts as inline SVG rendered by
  vl-convert: it needs no JavaScript and no network, so it renders the same in any browser, in
  a mail client or printed to PDF.
"""

import contextlib
import functools
import html
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import altair as alt
import numpy as np
import polars as pl

from mrc_core import conditions, cruise_points, load_aircraft, mach_curve
from mrc_core.cruise import (
    COST_INDEX_UNITS,
    build_model,
    evaluate_at_mach,
    max_level_absent_cause,
    resolve_backend,
    solve_speeds,
)
from mrc_core.validation import check_choice, format_number

DEFAULT_INPUTS = {
    "aircraft": "reference",
    "engine": "hbpr",
    "altitude_ft": 33000.0,
    "weight_lb": 400000.0,
    "wing_area_ft2": None,
    "sweep_deg": None,
    "korn_technology_factor": None,
    "thickness_ratio": None,
    "fuel_law": "d",
    "wave_drag": True,
    "isa_dev_c": 0.0,
    "fuel_lb": None,
    "reserve_fraction": 0.10,
    "engines_operating": None,  # all the airplane's engines
    "rating": "mct",  # the thrust rating of the max level-flight Mach
    "cost_index": (0.0, 50.0, 100.0),
    "cost_index_unit": "boeing",  # or "airbus": the cost indices (and CI_GRID) in kg/min
}
# how a cost index's unit is named in tables, captions and chart axes
COST_INDEX_UNIT_NAMES = {"boeing": "Boeing 100 lb/h", "airbus": "Airbus kg/min"}
MACH_GRID = np.linspace(0.5, 0.95, 200)
CI_GRID = np.linspace(0.0, 500.0, 26)
FUEL_LAWS = ("a", "b", "c", "d")
POINT_LABELS = {"mrc": "MRC", "lrc": "LRC", "econ": "ECON", "md": "M_MD", "max_level": "max level"}

# (field, header, format) of the cruise tables
POINT_COLUMNS = (
    ("mach", "Mach", "{:.4f}"),
    ("tas_kt", "TAS kt", "{:.1f}"),
    ("sar_nm_per_1000lb", "SAR nm/1000 lb", "{:.2f}"),
    ("range_nm", "range nm", "{:,.0f}"),
    ("fuel_flow_lb_per_h", "fuel flow lb/h", "{:,.0f}"),
    ("cl", "C_L", "{:.4f}"),
    ("cd", "C_D", "{:.5f}"),
    ("wave_drag_fraction", "C_Dw/C_D", "{:.2%}"),
    ("mach_cr", "M_CR", "{:.4f}"),
    ("mach_dd", "M_DD", "{:.4f}"),
    ("thrust_margin_lb", "thrust margin lb", "{:,.0f}"),
)
DELTA_COLUMNS = (
    ("mach_with", "Mach with C_Dw", "{:.4f}"),
    ("mach_without", "Mach without", "{:.4f}"),
    ("mach_delta_pct", "ΔMach %", "{:+.2f}"),
    ("range_with", "range with nm", "{:,.0f}"),
    ("range_without", "range without nm", "{:,.0f}"),
    ("range_delta_pct", "Δrange %", "{:+.2f}"),
    ("sar_with", "SAR with nm/1000 lb", "{:.2f}"),
    ("sar_without", "SAR without nm/1000 lb", "{:.2f}"),
    ("sar_delta_pct", "ΔSAR %", "{:+.2f}"),
)
FUEL_LAW_COLUMNS = (
    ("range_without", "MRC range, no wave drag nm", "{:,.0f}"),
    ("range_with", "MRC range, with wave drag nm", "{:,.0f}"),
    ("range_delta_pct", "Δrange %", "{:+.2f}"),
    ("mach_without", "M_MRC, no wave drag", "{:.4f}"),
    ("mach_with", "M_MRC, with wave drag", "{:.4f}"),
    ("mach_delta_pct", "ΔM_MRC %", "{:+.2f}"),
)
FLAG_COLUMNS = ("converged", "thrust_feasible", "above_mmo")


def solver_inputs(inputs: dict) -> dict:
    """`cruise_points` keyword arguments (no cost index, but its unit) from an explorer/CLI
    input dict."""
    merged = {**DEFAULT_INPUTS, **inputs}
    merged.pop("cost_index")
    return merged


def cost_indices(inputs: dict) -> np.ndarray:
    """The user's cost indices as a float array (ValueError if empty or not numbers)."""
    values = inputs.get("cost_index", DEFAULT_INPUTS["cost_index"])
    if isinstance(values, str):
        values = parse_cost_indices(values)
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.size == 0:
        raise ValueError("cost_index: give at least one cost index (e.g. 0, 50, 100)")
    return array


def parse_cost_indices(text: str) -> list[float]:
    """'0, 50 100' → [0.0, 50.0, 100.0]; ValueError naming the bad entry."""
    items = [item for item in text.replace(",", " ").split() if item]
    values = []
    for item in items:
        try:
            values.append(float(item))
        except ValueError:
            raise ValueError(f"cost_index = {item!r} is not a number") from None
    if not values:
        raise ValueError("cost_index: give at least one cost index (e.g. 0, 50, 100)")
    return values


@dataclass(frozen=True)
class CruiseView:
    """Everything shown for one flight condition."""

    inputs: dict
    description: str
    mmo: float
    table: pl.DataFrame  # one row per operating point, current wave-drag setting
    delta: pl.DataFrame  # with / without wave drag, per operating point
    fuel_laws: pl.DataFrame  # Table 4: MRC per fuel law, with / without wave drag
    curve: pl.DataFrame  # fields along Mach, both wave-drag models (column `model`)
    econ_curve: pl.DataFrame  # M_ECON etc. against cost index, both models
    elapsed_ms: float


def _row(fields: dict, index) -> dict:
    row = {}
    for name, values in fields.items():
        value = np.asarray(values)[index].item()
        row[name] = value
    return row


def _pct(new, old):
    if new is None or old is None or not (math.isfinite(new) and math.isfinite(old)) or old == 0:
        return float("nan")
    return 100.0 * (new - old) / old


def cached_aircraft(name_or_path):
    """`load_aircraft`, re-read only when the file changes (TOML parsing costs milliseconds)."""
    return _load_aircraft(*_aircraft_key(name_or_path))


def _aircraft_key(name_or_path) -> tuple:
    text = str(name_or_path)
    path = Path(text)
    return text, path.stat().st_mtime_ns if path.exists() else None


@functools.lru_cache(maxsize=32)
def _load_aircraft(text: str, stamp):
    return load_aircraft(text)


@contextlib.contextmanager
def _one_solver_thread():
    """Solve one condition (a few dozen points) on the calling thread: numba's thread pool only
    adds hand-offs there, which cost tens of ms when the cores are busy (a browser drawing the
    charts, other work), for a 4 ms solve. The setting is the calling thread's and is restored."""
    try:
        import numba
    except ImportError:
        yield
        return
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


# Per-condition solves, cached: a control that leaves a part's inputs alone (the wave-drag
# switch, the cost indices, the fuel law for the other laws' MRC) reuses it, and so does a
# return to an earlier condition. `key` is the sorted solver inputs with the airplane as
# (name or path, file stamp); results are read-only.


def _solver_kwargs(key: tuple) -> dict:
    """`cruise_points` keywords from a key (the airplane loaded, the engine looked up)."""
    kwargs = dict(key)
    aircraft = _load_aircraft(*kwargs["aircraft"])
    kwargs["aircraft"] = aircraft
    kwargs["engine"] = aircraft.engine(kwargs["engine"])
    return kwargs


_BOTH = np.array([True, False])[:, None]  # row 0: with wave drag, row 1: without


@functools.lru_cache(maxsize=64)
def _solve_points(key: tuple, ci: tuple, unit: str = "boeing"):
    """Every operating point, with (row 0) and without (row 1) wave drag, per cost index (in
    `unit`, boeing or airbus)."""
    return cruise_points(
        cost_index=np.array(ci), cost_index_unit=unit, wave_drag=_BOTH, **_solver_kwargs(key)
    )


@functools.lru_cache(maxsize=256)
def _solve_law_mrc(key: tuple, law: str) -> dict:
    """MRC Mach and range with and without wave drag under fuel law `law` (Table 4): only the
    MRC root and these two fields (as `pipelines.sweep` does), a third of `cruise_points`."""
    inputs = _solver_kwargs(key) | {"fuel_law": law, "wave_drag": _BOTH[:, 0]}
    model = build_model(conditions(**inputs))
    root = solve_speeds(model, lrc=False)["mrc"]
    return evaluate_at_mach(model, root.mach, root, fields=("mach", "range_nm"))


@functools.lru_cache(maxsize=64)
def _solve_curve(key: tuple, mach_grid: tuple) -> dict:
    """The point fields along the Mach grid, with (row 0) and without (row 1) wave drag."""
    return mach_curve(mach=np.array(mach_grid), wave_drag=_BOTH, **_solver_kwargs(key))


def _cache_key(kwargs: dict) -> tuple[tuple, bool]:
    """The solver inputs as a key, and whether it is hashable (array inputs are not)."""
    key = tuple(sorted((k, _aircraft_key(v) if k == "aircraft" else v) for k, v in kwargs.items()))
    try:
        hash(key)
    except TypeError:
        return key, False
    return key, True


def compute_view(inputs: dict, mach_grid=MACH_GRID) -> CruiseView:
    """Solve one condition for the explorer/report; ValueError on invalid inputs."""
    start = time.perf_counter()
    kwargs = solver_inputs(inputs)
    user_ci = cost_indices(inputs)
    wave_now = kwargs.pop("wave_drag")
    if not isinstance(wave_now, bool | np.bool_):
        raise ValueError(f"wave_drag = {wave_now!r} must be true or false")
    wave_now = bool(wave_now)
    unit = check_choice("cost_index_unit", kwargs.pop("cost_index_unit"), COST_INDEX_UNITS)
    shown = dict(kwargs)
    aircraft = cached_aircraft(kwargs["aircraft"])
    aircraft.engine(kwargs["engine"])  # ValueError naming an unknown engine
    ci = np.concatenate([user_ci, CI_GRID])
    grid = tuple(np.asarray(mach_grid, dtype=float).tolist())
    key, cacheable = _cache_key(kwargs)
    others = [law for law in FUEL_LAWS if law != kwargs["fuel_law"]]
    # array inputs make an unhashable key: then the same solves run uncached
    points_of, law_mrc_of, curve_of = (
        solve if cacheable else solve.__wrapped__
        for solve in (_solve_points, _solve_law_mrc, _solve_curve)
    )
    law_key = tuple(item for item in key if item[0] != "fuel_law")
    with _one_solver_thread():
        result = points_of(key, tuple(ci.tolist()), unit)
        law_mrc = {law: law_mrc_of(law_key, law) for law in others}
        fields = curve_of(key, grid)
    now = 0 if wave_now else 1
    rows, deltas = [], []
    order = [("mrc", None), ("lrc", None)]
    order += [("econ", j) for j in range(user_ci.size)]
    order += [("md", None), ("max_level", None)]
    for point, j in order:
        col = 0 if j is None else j
        point_fields = result.points[point]
        key_ = point if j is None else f"econ_{user_ci[j]:g}"
        label = POINT_LABELS[point] + ("" if j is None else f" CI {user_ci[j]:g}")
        with_w, without = _row(point_fields, (0, col)), _row(point_fields, (1, col))
        current = without if now else with_w
        if point == "max_level" and not current["converged"]:
            md = _row(result.points["md"], (now, 0))
            current = current | {"absent": max_level_absent_cause(md)}
        rows.append(
            {"point_id": key_, "point": label, "cost_index": None if j is None else user_ci[j]}
            | current
        )
        deltas.append(
            {
                "point_id": key_,
                "point": label,
                "mach_with": with_w["mach"],
                "mach_without": without["mach"],
                "mach_delta_pct": _pct(with_w["mach"], without["mach"]),
                "range_with": with_w["range_nm"],
                "range_without": without["range_nm"],
                "range_delta_pct": _pct(with_w["range_nm"], without["range_nm"]),
                "sar_with": with_w["sar_nm_per_1000lb"],
                "sar_without": without["sar_nm_per_1000lb"],
                "sar_delta_pct": _pct(with_w["sar_nm_per_1000lb"], without["sar_nm_per_1000lb"]),
            }
        )
    table = pl.DataFrame(rows, infer_schema_length=None)
    delta = pl.DataFrame(deltas, infer_schema_length=None)

    econ = result.points["econ"]
    n = user_ci.size
    models = np.repeat(MODEL_DOMAIN, CI_GRID.size)
    econ_curve = pl.DataFrame(
        {
            "cost_index": np.tile(CI_GRID, 2),
            "model": models,
            **{
                name: np.ravel(np.asarray(econ[name])[:, n:])
                for name in ("mach", "tas_kt", "range_nm", "fuel_flow_lb_per_h")
            },
        }
    )

    law_rows = []
    for law in FUEL_LAWS:
        if law == kwargs["fuel_law"]:
            mrc = {k: np.asarray(v)[:, 0] for k, v in result.points["mrc"].items()}
        else:
            mrc = law_mrc[law]
        mw, mo_ = float(mrc["mach"][0]), float(mrc["mach"][1])
        rw, ro = float(mrc["range_nm"][0]), float(mrc["range_nm"][1])
        law_rows.append(
            {
                "point_id": f"law_{law}",
                "point": f"fuel law ({law})",
                "range_without": ro,
                "range_with": rw,
                "range_delta_pct": _pct(rw, ro),
                "mach_without": mo_,
                "mach_with": mw,
                "mach_delta_pct": _pct(mw, mo_),
            }
        )
    fuel_laws = pl.DataFrame(law_rows)

    frame = {
        k: np.ravel(np.asarray(v, dtype=float))
        for k, v in fields.items()
        if k not in FLAG_COLUMNS and k != "iterations"
    }
    # Too slow for the polar: C_L puts the Korn M_DD (eq 12) at or below 0, so no curve there
    outside = frame["mach_dd"] <= 0.0
    frame = {k: v if k == "mach" else np.where(outside, np.nan, v) for k, v in frame.items()}
    curve = pl.DataFrame({**frame, "model": np.repeat(MODEL_DOMAIN, len(grid))})

    cond = result.conditions
    description = (
        f"{aircraft.name} / {cond.engine.name.upper()} ×{cond.engines_operating}"
        f"{'' if cond.engines_operating == cond.engine.count else ' (engine out)'} "
        f"{kwargs['rating'].upper()}, "
        f"FL{kwargs['altitude_ft'] / 100:.0f} ({kwargs['altitude_ft']:,.0f} ft) "
        f"ISA{kwargs['isa_dev_c']:+g} °C, W = {kwargs['weight_lb']:,.0f} lb, "
        f"fuel law ({kwargs['fuel_law']}), {'with' if wave_now else 'without'} wave drag, "
        f"CI {', '.join(f'{c:g}' for c in user_ci)}"
        + (f" ({COST_INDEX_UNIT_NAMES[unit]})" if unit != "boeing" else "")
    )
    elapsed = (time.perf_counter() - start) * 1000.0
    return CruiseView(
        inputs={
            **shown,
            "wave_drag": wave_now,
            "cost_index": [float(c) for c in user_ci],
            "cost_index_unit": unit,
        },
        description=description,
        mmo=float(aircraft.mmo),
        table=table,
        delta=delta,
        fuel_laws=fuel_laws,
        curve=curve,
        econ_curve=econ_curve,
        elapsed_ms=elapsed,
    )


def warm_up() -> float:
    """Compile/load the solver kernel and build the chart templates once (seconds)."""
    start = time.perf_counter()
    if resolve_backend("auto") == "numba":
        from mrc_core.cli import announce_compiles
        from mrc_core.kernel import warm_up as compile_kernels

        announce_compiles()  # a first run on the machine compiles: say so on stderr

        compile_kernels()
    view = compute_view({})
    cruise_specs(view)
    html_table(view.table, POINT_COLUMNS, "warm-up")
    return time.perf_counter() - start


# ---------------------------------------------------------------------------------- formatting


def format_value(value, pattern: str = "{:.4g}") -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float) and not math.isfinite(value):
        return "—"
    if isinstance(value, int | float):
        text = pattern.format(value)
        if text.startswith("-") and not any(ch in "123456789" for ch in text):
            text = text[1:]  # "-0" → "0"
        return text
    return str(value)


def _flags(row: dict) -> str:
    if "converged" not in row:
        return ""
    if not row["converged"]:
        return row.get("absent") or "not converged"
    notes = []
    if row.get("thrust_feasible") is False and row.get("point_id") != "max_level":
        notes.append("thrust-limited")
    if row.get("above_mmo"):
        notes.append("above M_MO")
    return ", ".join(notes) or "ok"


def table_rows(df: pl.DataFrame, columns) -> tuple[list[str], list[list[str]]]:
    """Header and formatted cells (first column the row label, last the flags if present)."""
    flags = "converged" in df.columns
    header = ["point"] + [label for _, label, _ in columns] + (["status"] if flags else [])
    body = []
    for row in df.iter_rows(named=True):
        cells = [str(row["point"])]
        dead = flags and not row["converged"]
        for name, _, pattern in columns:
            cells.append("—" if dead else format_value(row[name], pattern))
        if flags:
            cells.append(_flags(row))
        body.append(cells)
    return header, body


def text_table(df: pl.DataFrame, columns) -> str:
    """A fixed-width text table (script mode)."""
    header, body = table_rows(df, columns)
    rows = [header, *body]
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = [
        "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w)
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        )
        for r in rows
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _data_value(value) -> str:
    if value is None:
        return "nan"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else "nan"
    return html.escape(str(value))


def html_table(
    df: pl.DataFrame,
    columns,
    table_id: str,
    caption: str = "",
    selected: set[str] | None = None,
    key: str = "point_id",
    label: str = "point",
) -> str:
    """An HTML table; cells carry data-field / data-value, rows data-point (the key)."""
    flags = "converged" in df.columns
    selected = selected or set()
    out = [f'<table class="mrc-table" id="{table_id}" data-table="{table_id}">']
    if caption:
        out.append(f"<caption>{html.escape(caption)}</caption>")
    heads = [label] + [h for _, h, _ in columns] + (["status"] if flags else [])
    out.append(
        "<thead><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in heads) + "</tr></thead>"
    )
    out.append("<tbody>")
    for row in df.iter_rows(named=True):
        point_key = html.escape(str(row.get(key, row.get(label))))
        dead = flags and not row["converged"]
        classes = []
        if point_key in selected:
            classes.append("selected")
        if dead:
            classes.append("not-converged")
        cls = f' class="{" ".join(classes)}"' if classes else ""
        cells = [f'<th scope="row" data-field="{label}">{html.escape(str(row[label]))}</th>']
        for name, _, pattern in columns:
            value = row[name]
            text = "—" if dead else format_value(value, pattern)
            shown = "nan" if dead else _data_value(value)
            cells.append(f'<td data-field="{name}" data-value="{shown}">{html.escape(text)}</td>')
        if flags:
            status = _flags(row)
            bad = " flag" if status != "ok" else ""
            cells.append(f'<td data-field="status" class="status{bad}">{html.escape(status)}</td>')
        out.append(f'<tr data-point="{point_key}"{cls}>' + "".join(cells) + "</tr>")
    out.append("</tbody></table>")
    return "".join(out)


TABLE_CSS = """
.mrc-table{border-collapse:collapse;font:13px/1.35 system-ui,sans-serif;margin:.4em 0 1.2em;
  display:block;max-width:100%;overflow-x:auto}
.mrc-table caption{text-align:left;font-weight:600;padding:.2em 0}
.mrc-table th,.mrc-table td{border-bottom:1px solid #ddd;padding:.2em .55em;text-align:right;
  white-space:nowrap}
.mrc-table th[scope=row]{text-align:left}
.mrc-table thead th{border-bottom:2px solid #888;background:#f4f4f4}
.mrc-table tr.selected{background:#fff3bf}
.mrc-table tr.not-converged td{color:#999}
.mrc-table td.flag{color:#b00020;font-weight:600}
"""


# -------------------------------------------------------------------------------------- charts
#
# The cruise charts are plain Vega-Lite dicts (altair's object tree costs ~50 ms a layered
# chart, half the explorer's 100 ms budget): their structure — marks, encodings, tooltips, the
# click selection — is built once; an update only fills in the named `datasets`, straight from
# the view's numpy columns (no polars round trips). The 200-point Mach curve goes as one row per
# wave-drag model holding its columns as arrays (no key repeated per point), flattened in the
# browser, and the drag and thrust charts derive their long form from it there (`filter`,
# `fold`). `explorer_spec` puts the five charts in one spec, so the explorer sends each dataset
# once and the selection spans the SAR and range charts.

MODEL_DOMAIN = ["with wave drag", "without wave drag"]
MODEL_COLORS = {"domain": MODEL_DOMAIN, "range": ["#1f77b4", "#9e9e9e"]}
MACH_AXIS = {"domain": [0.5, 0.95]}
SELECTION = "pick"  # click an operating point (MRC, LRC, ECON…) to highlight its table row
DRAG_COMPONENTS = ("parasitic", "induced", "wave")
FORCES = ("thrust_available_lb", "drag_lb")  # the thrust chart's two lines
CHART_SIZE = {"width": 430, "height": 260}

# name → columns of the chart datasets (text columns first; the rest are numbers)
DATASETS = {
    "curve": ("model", "mach", "sar_nm_per_1000lb", "range_nm", "cd_wave"),  # both models
    "current": ("mach", "parasitic", "induced", "wave", "total", *FORCES),  # the shown model
    "markers": (
        "point_id",
        "point",
        "mach",
        "tas_kt",
        "sar_nm_per_1000lb",
        "range_nm",
        "fuel_flow_lb_per_h",
        "drag_lb",
        "thrust_margin_lb",
    ),
    "mmo": ("label", "mach"),
    "top": ("point", "mach", "drag_lb"),
    "econ_curve": ("model", "cost_index", "mach", "tas_kt", "range_nm", "fuel_flow_lb_per_h"),
    "econ_points": ("point", "cost_index", "mach", "range_nm"),
}
_ARRAYS = {"curve", "current", "econ_curve"}  # rows (one per model) holding arrays


def _source(name: str, then: tuple = ()) -> dict:
    """A layer's `data` and `transform`: an array dataset is flattened to one row per Mach (or
    cost index) in the browser, then `then` applies."""
    steps = [{"flatten": [c for c in DATASETS[name] if c != "model"]}] if name in _ARRAYS else []
    layer = {"data": {"name": name}}
    if steps or then:
        layer["transform"] = [*steps, *then]
    return layer


def _numbers(values) -> list:
    """JSON-ready numbers (nested lists for a 2-d array) to 7 significant digits (far beyond
    what a chart or tooltip shows, half the bytes of full precision); NaN, ±inf become null."""
    x = np.asarray(values, dtype=float)
    finite = np.isfinite(x)
    exponent = np.zeros(x.shape)
    nonzero = finite & (x != 0.0)
    exponent[nonzero] = np.floor(np.log10(np.abs(x[nonzero]))) - 6.0
    # k·10^e with k a 7-digit integer: dividing by (or multiplying with) an exact power of ten
    # gives the double nearest that decimal, so JSON shows those (at most 7) digits.
    scale = 10.0 ** np.abs(exponent)
    with np.errstate(invalid="ignore"):
        rounded = np.where(exponent < 0.0, np.round(x * scale) / scale, np.round(x / scale) * scale)
    if finite.all():
        return rounded.tolist()
    out = rounded.astype(object)
    out[~finite] = None
    return out.tolist()


def _rows(columns: dict) -> list[dict]:
    """Row objects from equally long columns (name → list of text, or array of numbers)."""
    numeric = [name for name, v in columns.items() if not isinstance(v, list)]
    numbers = dict(zip(numeric, _numbers([columns[n] for n in numeric]), strict=True))
    cells = [numbers.get(name, columns[name]) for name in columns]
    return [dict(zip(columns, row, strict=True)) for row in zip(*cells, strict=True)]


def _by_model(df: pl.DataFrame, columns: dict) -> list[dict]:
    """One row per wave-drag model of `df` holding its columns (name → array) as arrays."""
    models = df.get_column("model").to_numpy()
    out = []
    for model in MODEL_DOMAIN:
        chosen = models == model
        numbers = _numbers([v[chosen] for v in columns.values()])
        out.append({"model": model, **dict(zip(columns, numbers, strict=True))})
    return out


def _col(df: pl.DataFrame, name: str) -> np.ndarray:
    return df.get_column(name).to_numpy()


def _tip(field: str, title: str | None = None, fmt: str | None = None, kind="quantitative"):
    tip = {"field": field, "type": kind}
    if title:
        tip["title"] = title
    if fmt:
        tip["format"] = fmt
    return tip


def _q(field: str, **extra) -> dict:
    return {"field": field, "type": "quantitative", **extra}


def _n(field: str, **extra) -> dict:
    return {"field": field, "type": "nominal", **extra}


_MACH_X = _q("mach", title="Mach", scale=dict(MACH_AXIS))
_POINT_TIPS = [
    _tip("point", kind="nominal"),
    _tip("mach", fmt=".4f"),
    _tip("tas_kt", "TAS kt", ".1f"),
    _tip("sar_nm_per_1000lb", "SAR nm/1000 lb", ".2f"),
    _tip("range_nm", "range nm", ",.0f"),
    _tip("fuel_flow_lb_per_h", "fuel flow lb/h", ",.0f"),
    _tip("thrust_margin_lb", "thrust margin lb", ",.0f"),
]
_MMO_LAYER = {
    **_source("mmo"),
    "mark": {"type": "rule", "color": "#d62728", "strokeDash": [5, 3]},
    "encoding": {"x": _q("mach"), "tooltip": [_tip("label", "limit", kind="nominal")]},
}


def _selection(views: list[str]) -> dict:
    return {
        "name": SELECTION,
        "select": {"type": "point", "fields": ["point_id"], "on": "click", "clear": "dblclick"},
        "views": views,
    }


def _chart_vs_mach(name: str, field: str, title: str) -> dict:
    """SAR or range against Mach, both models, with the clickable operating points."""
    y = _q(field, title=title, scale={"zero": False})
    dots = {
        "name": f"{name}_points",  # the view the selection listens to
        **_source("markers"),
        "mark": {
            "type": "point",
            "filled": True,
            "color": "black",
            "cursor": "pointer",
            "clip": True,
        },
        "encoding": {
            "x": _q("mach"),
            "y": _q(field),
            "tooltip": _POINT_TIPS,
            "opacity": {"condition": {"param": SELECTION, "value": 1.0}, "value": 0.4},
            "size": {"condition": {"param": SELECTION, "value": 150}, "value": 70},
        },
    }
    labels = {
        **_source("markers"),
        "mark": {"type": "text", "align": "left", "dx": 6, "dy": -8, "fontSize": 11, "clip": True},
        "encoding": {"x": _q("mach"), "y": _q(field), "text": _n("point"), "tooltip": _POINT_TIPS},
    }
    lines = {
        **_source("curve"),
        "mark": {"type": "line", "clip": True},
        "encoding": {
            "x": _MACH_X,
            "y": y,
            "color": _n("model", scale=dict(MODEL_COLORS), title=None),
            "strokeDash": _n("model", legend=None),
            "tooltip": [
                _tip("model", kind="nominal"),
                _tip("mach", fmt=".4f"),
                _tip("sar_nm_per_1000lb", "SAR nm/1000 lb", ".2f"),
                _tip("range_nm", "range nm", ",.0f"),
                _tip("cd_wave", "C_Dw", ".5f"),
            ],
        },
    }
    return {
        "title": f"{title} against Mach",
        **CHART_SIZE,
        "layer": [lines, _MMO_LAYER, dots, labels],
    }


def _chart_drag(model: str) -> dict:
    order = list(DRAG_COMPONENTS)
    area = {
        **_source(
            "current",
            then=(
                {"fold": order, "as": ["component", "counts"]},
                {"calculate": f"indexof({json.dumps(order)}, datum.component)", "as": "rank"},
            ),
        ),
        "mark": {"type": "area", "opacity": 0.85, "clip": True},
        "encoding": {
            "x": _MACH_X,
            "y": _q("counts", stack="zero", title="drag counts (C_D × 10⁴)"),
            "color": _n(
                "component",
                sort=order,
                scale={"domain": order, "range": ["#8c9eff", "#80cbc4", "#ef5350"]},
                title="drag",
            ),
            "order": _q("rank"),
            "tooltip": [
                _tip("mach", fmt=".4f"),
                _tip("component", kind="nominal"),
                _tip("counts", fmt=".1f"),
                _tip("total", "total counts", ".1f"),
            ],
        },
    }
    return {
        "title": f"Drag breakdown against Mach ({model})",
        **CHART_SIZE,
        "layer": [area, _MMO_LAYER],
    }


def _chart_thrust(model: str, rating: str = "mct") -> dict:
    names = dict(zip(FORCES, (f"thrust available ({rating.upper()})", "drag"), strict=True))
    label = " : ".join(
        f"datum.force == {json.dumps(k)} ? {json.dumps(v)}" for k, v in names.items()
    )
    lines = {
        **_source(
            "current",
            then=(
                {"fold": list(FORCES), "as": ["force", "lb"]},
                {"calculate": label + " : datum.force", "as": "force"},
            ),
        ),
        "mark": {"type": "line", "clip": True},
        "encoding": {
            "x": _MACH_X,
            "y": _q("lb", title="lb", scale={"zero": False}),
            "color": _n("force", title=None),
            "tooltip": [
                _tip("force", kind="nominal"),
                _tip("mach", fmt=".4f"),
                _tip("lb", fmt=",.0f"),
            ],
        },
    }
    top = _operating_dots("top", _q("mach"), _q("drag_lb"), 90, _tip("drag_lb", "drag lb", ",.0f"))
    return {
        "title": f"Thrust available ({rating.upper()}) and drag ({model})",
        **CHART_SIZE,
        "layer": [lines, _MMO_LAYER, top],
    }


def _operating_dots(source: str, x: dict, y: dict, size: int, value_tip: dict) -> dict:
    """A layer of black dots for the operating points, the tooltip naming the point, its Mach
    and `value_tip`."""
    return {
        **_source(source),
        "mark": {"type": "point", "filled": True, "size": size, "color": "black", "clip": True},
        "encoding": {
            "x": x,
            "y": y,
            "tooltip": [_tip("point", kind="nominal"), _tip("mach", fmt=".4f"), value_tip],
        },
    }


def _chart_econ(unit: str = "boeing") -> dict:
    lines = {
        **_source("econ_curve"),
        "mark": {"type": "line"},
        "encoding": {
            "x": _q("cost_index", title=f"cost index ({COST_INDEX_UNIT_NAMES[unit]})"),
            "y": _q("mach", title="M_ECON", scale={"zero": False}),
            "color": _n("model", scale=dict(MODEL_COLORS), title=None),
            "strokeDash": _n("model", legend=None),
            "tooltip": [
                _tip("model", kind="nominal"),
                _tip("cost_index", f"CI ({COST_INDEX_UNIT_NAMES[unit]})", ".0f"),
                _tip("mach", fmt=".4f"),
                _tip("range_nm", "range nm", ",.0f"),
            ],
        },
    }
    range_tip = _tip("range_nm", "range nm", ",.0f")
    dots = _operating_dots("econ_points", _q("cost_index"), _q("mach"), 80, range_tip)
    return {"title": "M_ECON against cost index", **CHART_SIZE, "layer": [lines, dots]}


@functools.cache
def _charts(model: str, unit: str = "boeing", rating: str = "mct") -> dict[str, dict]:
    """The five chart structures (no data) for the current wave-drag model, cost-index unit
    and thrust rating."""
    return {
        "sar": _chart_vs_mach("sar", "sar_nm_per_1000lb", "SAR nm/1000 lb"),
        "range": _chart_vs_mach("range", "range_nm", "range nm"),
        "drag": _chart_drag(model),
        "thrust": _chart_thrust(model, rating),
        "econ": _chart_econ(unit),
    }


CHART_DATASETS = {
    "sar": ("curve", "markers", "mmo"),
    "range": ("curve", "markers", "mmo"),
    "drag": ("current", "mmo"),
    "thrust": ("current", "top", "mmo"),
    "econ": ("econ_curve", "econ_points"),
}
_INDEPENDENT = {"scale": {"color": "independent", "strokeDash": "independent"}}


def _current_model(view: CruiseView) -> str:
    return MODEL_DOMAIN[0] if view.inputs["wave_drag"] else MODEL_DOMAIN[1]


def _view_charts(view: CruiseView) -> dict[str, dict]:
    """The chart structures of a view: its wave-drag model, cost-index unit and rating."""
    unit = view.inputs.get("cost_index_unit", "boeing")
    return _charts(_current_model(view), unit, view.inputs.get("rating", "mct"))


def markers(view: CruiseView) -> pl.DataFrame:
    """The converged operating points drawn (and selectable) on the SAR and range charts."""
    return view.table.filter(pl.col("converged")).select(DATASETS["markers"])


def chart_datasets(view: CruiseView, names=tuple(DATASETS)) -> dict[str, list[dict]]:
    """The charts' named datasets for one view, straight from its numpy columns."""
    curve, table = view.curve, view.table
    out = {}
    if "curve" in names:
        out["curve"] = _by_model(curve, {c: _col(curve, c) for c in DATASETS["curve"][1:]})
    if "current" in names:
        now = _col(curve, "model") == _current_model(view)
        columns = [_col(curve, "mach")]
        columns += [_col(curve, f"cd_{part}") * 1e4 for part in DRAG_COMPONENTS]
        columns += [_col(curve, "cd") * 1e4, *(_col(curve, force) for force in FORCES)]
        numbers = _numbers([c[now] for c in columns])
        out["current"] = [dict(zip(DATASETS["current"], numbers, strict=True))]
    shown = np.flatnonzero(_col(table, "converged")).tolist()
    ids = table.get_column("point_id").to_list()

    def rows(name, which):
        return _rows({c: _pick(table, c, which) for c in DATASETS[name]})

    if "markers" in names:
        out["markers"] = rows("markers", shown)
    if "mmo" in names:
        out["mmo"] = _rows({"label": [f"M_MO {view.mmo:g}"], "mach": np.array([view.mmo])})
    if "top" in names:
        out["top"] = rows("top", [i for i in shown if ids[i] == "max_level"])
    if "econ_curve" in names:
        econ = view.econ_curve
        out["econ_curve"] = _by_model(econ, {c: _col(econ, c) for c in DATASETS["econ_curve"][1:]})
    if "econ_points" in names:
        ci = table.get_column("cost_index").to_list()
        out["econ_points"] = rows("econ_points", [i for i in shown if ci[i] is not None])
    return out


def _pick(table: pl.DataFrame, column: str, rows: list[int]):
    if column in ("point_id", "point", "label"):
        values = table.get_column(column).to_list()
        return [values[i] for i in rows]
    return _col(table, column).astype(float)[rows]


def _single(name: str, chart: dict, datasets: dict[str, str]) -> dict:
    spec = {"$schema": alt.SCHEMA_URL, **chart}
    if name in ("sar", "range"):
        spec["params"] = [_selection([f"{name}_points"])]
    spec["datasets"] = {k: datasets[k] for k in CHART_DATASETS[name]}
    return spec


def sar_spec(view: CruiseView) -> dict:
    return _single("sar", _view_charts(view)["sar"], chart_datasets(view))


def range_spec(view: CruiseView) -> dict:
    return _single("range", _view_charts(view)["range"], chart_datasets(view))


def drag_spec(view: CruiseView) -> dict:
    return _single("drag", _view_charts(view)["drag"], chart_datasets(view))


def thrust_spec(view: CruiseView) -> dict:
    return _single("thrust", _view_charts(view)["thrust"], chart_datasets(view))


def econ_spec(view: CruiseView) -> dict:
    return _single("econ", _view_charts(view)["econ"], chart_datasets(view))


def cruise_specs(view: CruiseView) -> dict[str, dict]:
    """The five charts as separate Vega-Lite dicts (name → spec), e.g. for `mrc report`."""
    datasets = chart_datasets(view)
    charts = _view_charts(view)
    return {name: _single(name, chart, datasets) for name, chart in charts.items()}


def _clickable(chart: dict) -> dict:
    """A chart whose operating points select table rows (the explorer's, not a static file's)."""
    return {**chart, "title": chart["title"] + " (click a point)"}


def explorer_spec(view: CruiseView) -> dict:
    """The five charts in one Vega-Lite spec (two per row) sharing its datasets: the explorer
    sends the Mach curve once, and a click on an operating point in either the SAR or the
    range chart selects it (`point_id`) in both."""
    charts = _view_charts(view)
    return {
        "$schema": alt.SCHEMA_URL,
        "datasets": chart_datasets(view),
        "params": [_selection(["sar_points", "range_points"])],
        "vconcat": [
            {
                "hconcat": [_clickable(charts["sar"]), _clickable(charts["range"])],
                "resolve": _INDEPENDENT,
            },
            {"hconcat": [charts["drag"], charts["thrust"]], "resolve": _INDEPENDENT},
            charts["econ"],
        ],
        "resolve": _INDEPENDENT,
        "spacing": 24,
    }


# ------------------------------------------------------------------------------------- reports


def chart_svg(spec) -> str:
    """A chart (Vega-Lite dict or altair chart) as inline SVG, rendered by vl-convert."""
    import vl_convert

    if not isinstance(spec, dict):
        spec = spec.to_dict()
    svg = vl_convert.vegalite_to_svg(spec)
    if svg.startswith("<?xml"):
        svg = svg.split("?>", 1)[1]
    return svg


def _page(title: str, body: list[str]) -> str:
    css = (
        TABLE_CSS
        + """
body{font:14px/1.45 system-ui,sans-serif;margin:1.5em 2em;color:#222;max-width:1500px}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}
.charts{display:flex;flex-wrap:wrap;gap:1em}.chart{border:1px solid #eee;padding:.3em}
pre{background:#f7f7f7;padding:.6em;overflow:auto;font-size:12px}
.note{color:#555}
.warning{color:#8a4b00;background:#fff4e0;border-left:4px solid #e69500;padding:.4em .7em}
"""
    )
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title><style>{css}</style></head><body>"
        + "\n".join(body)
        + "</body></html>\n"
    )


def _charts_block(charts: dict) -> str:
    parts = [
        f'<figure class="chart" data-chart="{name}">{chart_svg(chart)}</figure>'
        for name, chart in charts.items()
    ]
    return '<div class="charts">' + "".join(parts) + "</div>"


def _input_text(value) -> str:
    """An input as a reader writes it: 'default', 'yes'/'no', 33,000, '0, 50, 100'."""
    if value is None:
        return "default"
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, list | tuple):
        return ", ".join(_input_text(v) for v in value)
    if isinstance(value, float | int):
        return format_number(float(value))
    return str(value)


def _inputs_table(inputs: dict) -> str:
    rows = "".join(
        f"<tr><th scope='row'>{html.escape(k)}</th><td data-field='{html.escape(k)}'>"
        f"{html.escape(_input_text(v))}</td></tr>"
        for k, v in inputs.items()
    )
    return f'<table class="mrc-table" id="inputs"><tbody>{rows}</tbody></table>'


def point_report_html(inputs: dict) -> str:
    """The HTML of `mrc report --point`: inputs, cruise tables, charts, diagnostics."""
    view = compute_view(inputs)
    diag = view.table.filter(
        ~pl.col("converged") | ~pl.col("thrust_feasible") | pl.col("above_mmo")
    )
    caption = (
        f"MRC, LRC, ECON ({COST_INDEX_UNIT_NAMES[view.inputs['cost_index_unit']]}), M_MD, max level"
    )
    body = [
        "<h1>Cruise performance at one condition</h1>",
        f"<p class='note'>{html.escape(view.description)}</p>",
        "<h2>Inputs</h2>",
        _inputs_table(view.inputs),
        "<h2>Operating points</h2>",
        html_table(view.table, POINT_COLUMNS, "points", caption),
        html_table(view.delta, DELTA_COLUMNS, "wave-delta", "With / without wave drag"),
        html_table(view.fuel_laws, FUEL_LAW_COLUMNS, "fuel-laws", "MRC by fuel law (Table 4)"),
        "<h2>Charts</h2>",
        _charts_block(cruise_specs(view)),
        "<h2>Solver diagnostics</h2>",
        f"<p>{diag.height} of {view.table.height} operating points are not converged, "
        "thrust-limited or above M_MO.</p>",
    ]
    if diag.height:
        body.append(html_table(diag, POINT_COLUMNS[:1], "diagnostics"))
    return _page("mrc point report", body)


def check_out(out: str | Path, name: str = "out") -> Path:
    """The report's output path: ValueError if it is a directory or its folder cannot be made
    (checked before anything is computed)."""
    path = Path(out)
    if path.is_dir():
        raise ValueError(
            f"{name} = {str(out)!r} is a directory; give the path of an .html file "
            f"(e.g. {str(path / 'report.html')!r})"
        )
    for parent in path.parents:
        if parent.exists() and not parent.is_dir():
            raise ValueError(f"{name} = {str(out)!r}: {str(parent)!r} is a file, not a folder")
    return path


def _write(html_text_of, out: str | Path) -> Path:
    out = check_out(out)
    text = html_text_of()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as error:
        raise ValueError(f"out = {str(out)!r} cannot be written ({error.strerror})") from None
    return out


def write_point_report(inputs: dict, out: str | Path) -> Path:
    return _write(lambda: point_report_html(inputs), out)


# ------------------------------------------------------------------------------- sweep datasets

AXES = ("altitude_ft", "weight_lb", "wing_area_ft2", "sweep_deg", "engine", "bpr", "fuel_law")
SWEEP_POINTS = ("mrc", "lrc", "max_level")
REFERENCE_AXIS_VALUES = {
    "altitude_ft": 33000.0,
    "weight_lb": 400000.0,
    "wing_area_ft2": 3100.0,
    "sweep_deg": 35.0,
}
BEST_COLUMNS = (
    ("altitude_ft", "altitude ft", "{:,.0f}"),
    ("weight_lb", "weight lb", "{:,.0f}"),
    ("wing_area_ft2", "wing area ft²", "{:,.0f}"),
    ("sweep_deg", "sweep °", "{:.1f}"),
    ("engine", "engine", "{}"),
    ("fuel_law", "fuel law", "{}"),
    ("wave_drag", "wave drag", "{}"),
    ("mrc_mach", "M_MRC", "{:.4f}"),
    ("mrc_range_nm", "MRC range nm", "{:,.0f}"),
    ("mrc_sar_nm_per_1000lb", "MRC SAR nm/1000 lb", "{:.2f}"),
    ("lrc_mach", "M_LRC", "{:.4f}"),
    ("max_level_mach", "max level Mach", "{:.4f}"),
)


@dataclass(frozen=True)
class SweepDataset:
    """A `mrc sweep` output folder, read lazily."""

    path: Path
    points: pl.LazyFrame
    econ: pl.LazyFrame | None
    manifest: dict
    schema_names: tuple[str, ...]

    @property
    def columns(self) -> list[str]:
        return self.points.collect_schema().names()

    def axes(self) -> list[str]:
        names = self.columns
        return [a for a in (*AXES, "wave_drag") if a in names]

    def axis_values(self, axis: str) -> list:
        values = self.points.select(pl.col(axis).unique().sort()).collect()[axis].to_list()
        return values


# a sweep's hive layout (`pipelines.schemas`): partition keys engine=/fuel_law= read as strings
_HIVE = {"hive_partitioning": True, "hive_schema": {"engine": pl.String, "fuel_law": pl.String}}


def _schemas():
    try:
        from pipelines import schemas
    except ImportError:
        return None
    return schemas


def _validate(frame: pl.LazyFrame, kind: str, sample_rows: int = 100_000) -> pl.LazyFrame:
    """Validate against `pipelines.schemas` (points/econ): the columns and dtypes of the whole
    (lazy) dataset, and the data checks on its first `sample_rows` rows, so opening a
    10-million-row study stays fast."""
    schemas = _schemas()
    if schemas is None:
        return frame
    names = frame.collect_schema().names()
    schema = (schemas.points_schema if kind == "point" else schemas.econ_schema)(names)
    try:
        schema.validate(frame)
        schema.validate(frame.head(sample_rows).collect(), lazy=True)
    except Exception as error:  # pandera SchemaError(s): report as bad input
        raise ValueError(f"dataset fails the {kind}s schema: {error}") from None
    return frame


def open_dataset(path: str | Path) -> SweepDataset:
    """Open DIR/points (hive-partitioned parquet), DIR/econ and DIR/manifest.json lazily."""
    path = Path(path)
    points_dir = path / "points"
    if not points_dir.is_dir() or not any(points_dir.rglob("*.parquet")):
        raise ValueError(f"{path}: not a sweep dataset (no parquet files under {points_dir})")
    points = pl.scan_parquet(points_dir / "**" / "*.parquet", **_HIVE)
    points = _validate(points, "point")
    econ = None
    econ_dir = path / "econ"
    if econ_dir.is_dir() and any(econ_dir.rglob("*.parquet")):
        econ = _validate(pl.scan_parquet(econ_dir / "**" / "*.parquet", **_HIVE), "econ")
    manifest_path = path / "manifest.json"
    manifest = {}
    if manifest_path.exists():
        try:
            manifest = json.loads(manifest_path.read_text())
        except json.JSONDecodeError as error:
            raise ValueError(f"{manifest_path}: not valid JSON ({error})") from None
    names = ("points_schema", "econ_schema") if _schemas() is not None else ()
    return SweepDataset(path, points, econ, manifest, names)


def filter_frame(frame: pl.LazyFrame, selection: dict) -> pl.LazyFrame:
    """Keep rows whose axis values are in `selection[axis]` (a list; empty/None = all)."""
    for axis, values in selection.items():
        if values:
            frame = frame.filter(pl.col(axis).is_in(list(values)))
    return frame


def pinned_values(ds: SweepDataset, free: tuple[str, ...]) -> dict:
    """For every axis not in `free`, one value: the reference's when swept, else the first.
    `engine` and `bpr` name the same choice (bpr is the engine's), so freeing one frees both."""
    if {"engine", "bpr"} & set(free):
        free = (*free, "engine", "bpr")
    pinned = {}
    for axis in ds.axes():
        if axis in free:
            continue
        values = ds.axis_values(axis)
        if axis == "wave_drag" and True in values:
            pinned[axis] = True
        elif axis in REFERENCE_AXIS_VALUES and values:
            ref = REFERENCE_AXIS_VALUES[axis]
            pinned[axis] = min(values, key=lambda v: abs(v - ref))
        elif values:
            pinned[axis] = values[0]
    return pinned


def has_columns(frame: pl.LazyFrame, *columns: str) -> bool:
    """Whether the dataset has all these columns (a spec's `columns` may have left some out)."""
    names = frame.collect_schema().names()
    return all(c in names for c in columns)


def best_designs(frame: pl.LazyFrame, n: int = 10, by: str = "mrc_range_nm") -> pl.DataFrame | None:
    """The n converged design points with the largest `by` (converged MRC where the dataset has
    `mrc_converged`); None where it has no `by` column."""
    if not has_columns(frame, by):
        return None
    kept = pl.col(by).is_not_nan()
    if has_columns(frame, "mrc_converged"):
        kept = pl.col("mrc_converged") & kept
    return frame.filter(kept).sort([by, "point_id"], descending=[True, False]).head(n).collect()


# axis labels 250,000, not 250000 or 2.5e+5 (4.9 stays 4.9: "~" trims trailing zeros)
_THOUSANDS = alt.Axis(format=",~f")


def heatmap_chart(frame: pl.LazyFrame, x="altitude_ft", y="weight_lb", value="mrc_range_nm"):
    """`value` (mean) over x × y; None where the dataset has no `value` column, or x is y."""
    if value is None or x == y or not has_columns(frame, x, y, value):
        return None
    data = frame.group_by(x, y).agg(pl.col(value).mean()).collect()
    return (
        alt.Chart(data)
        .mark_rect()
        .encode(
            x=alt.X(f"{x}:O", title=x, axis=_THOUSANDS),
            y=alt.Y(f"{y}:O", title=y, sort="descending", axis=_THOUSANDS),
            color=alt.Color(f"{value}:Q", title=value, scale=alt.Scale(scheme="viridis")),
            tooltip=[f"{x}:O", f"{y}:O", alt.Tooltip(f"{value}:Q", format=",.4g")],
        )
        .properties(title=f"mean {value} over {x} × {y}", width=380, height=260)
    )


def variation_chart(frame: pl.LazyFrame, axis: str):
    """Paper-style variation plot (Figures 5, 7, 10, 11, 13): M_MRC and range against an axis
    (whichever of the two the dataset has; None where it has neither)."""
    lines = [
        (column, title, dash)
        for column, title, dash in (
            ("mrc_mach", "M_MRC", None),
            ("mrc_range_nm", "MRC range nm", [4, 2]),
        )
        if has_columns(frame, column)
    ]
    if not lines or not has_columns(frame, axis):
        return None
    data = (
        frame.group_by(axis, "wave_drag")
        .agg(pl.col(column).mean() for column, _, _ in lines)
        .sort(axis)
        .collect()
        .with_columns(
            model=pl.when(pl.col("wave_drag"))
            .then(pl.lit("with wave drag"))
            .otherwise(pl.lit("without wave drag"))
        )
    )
    formats = {"mrc_mach": ".4f", "mrc_range_nm": ",.0f"}
    base = alt.Chart(data).encode(
        x=alt.X(f"{axis}:Q", title=axis, scale=alt.Scale(zero=False), axis=_THOUSANDS),
        color=alt.Color("model:N", scale=MODEL_COLORS, title=None),
        tooltip=[f"{axis}:Q", "model:N"]
        + [alt.Tooltip(f"{column}:Q", format=formats[column]) for column, _, _ in lines],
    )
    layers = [
        base.mark_line(point=True, **({"strokeDash": dash} if dash else {})).encode(
            y=alt.Y(f"{column}:Q", title=title, scale=alt.Scale(zero=False))
        )
        for column, title, dash in lines
    ]
    title = "M_MRC (solid) and range (dashed)" if len(lines) == 2 else lines[0][1]
    return (
        alt.layer(*layers)
        .resolve_scale(y="independent")
        .properties(title=f"{title} against {axis}", width=380, height=240)
    )


def drag_breakdown_chart(frame: pl.LazyFrame, axis: str):
    """Figures 9 and 12: MRC drag counts by component against an axis (with wave drag); None
    where the dataset lacks the MRC drag breakdown."""
    if not has_columns(frame, axis, *(f"mrc_cd_{c}" for c in ("parasitic", "induced", "wave"))):
        return None
    data = (
        frame.filter(pl.col("wave_drag"))
        .group_by(axis)
        .agg(
            (pl.col("mrc_cd_parasitic").mean() * 1e4).alias("parasitic"),
            (pl.col("mrc_cd_induced").mean() * 1e4).alias("induced"),
            (pl.col("mrc_cd_wave").mean() * 1e4).alias("wave"),
        )
        .collect()
        .unpivot(index=axis, variable_name="component", value_name="counts")
    )
    return (
        alt.Chart(data)
        .mark_bar()
        .encode(
            x=alt.X(f"{axis}:O", title=axis, axis=_THOUSANDS),
            y=alt.Y("counts:Q", stack="zero", title="MRC drag counts"),
            color=alt.Color("component:N", sort=["parasitic", "induced", "wave"]),
            tooltip=[f"{axis}:O", "component:N", alt.Tooltip("counts:Q", format=".1f")],
        )
        .properties(title=f"MRC drag breakdown against {axis}", width=380, height=240)
    )


def sweep_summary(frame: pl.LazyFrame) -> pl.DataFrame:
    """Counts of design points and solver diagnostics per engine, fuel law and wave drag (the
    diagnostics whose columns the dataset has)."""
    names = set(frame.collect_schema().names())  # resolved once, not per aggregate
    keys = [k for k in ("engine", "fuel_law", "wave_drag") if k in names]
    converged = "mrc_converged" in names
    aggregates = [pl.len().alias("points")]
    if converged:
        aggregates.append((~pl.col("mrc_converged")).sum().alias("mrc_not_converged"))
    if "lrc_converged" in names:
        aggregates.append((~pl.col("lrc_converged")).sum().alias("lrc_not_converged"))
    if converged and "mrc_thrust_feasible" in names:
        limited = ~pl.col("mrc_thrust_feasible") & pl.col("mrc_converged")
        aggregates.append(limited.sum().alias("mrc_thrust_limited"))
    if "mrc_above_mmo" in names:
        aggregates.append(pl.col("mrc_above_mmo").sum().alias("mrc_above_mmo"))
    if "mrc_range_nm" in names:
        aggregates.append(pl.col("mrc_range_nm").max().alias("max_mrc_range_nm"))
    return frame.group_by(keys).agg(aggregates).sort(keys).collect()


# the number format of a float column of a sweep table, by the end of its name (the unit)
FLOAT_FORMATS = (
    ("mach", "{:.4f}"),  # M_MRC, mrc_mach_cr, ...
    ("_ft", "{:,.0f}"),
    ("_ft2", "{:,.0f}"),
    ("_lb", "{:,.0f}"),
    ("_nm", "{:,.0f}"),
    ("_lb_per_h", "{:,.0f}"),
    ("_nm_per_1000lb", "{:.2f}"),
    ("_deg", "{:.1f}"),
    ("_kt", "{:.1f}"),
    ("_c", "{:+g}"),
    ("bpr", "{:g}"),
    ("cost_index", "{:g}"),
)


def float_pattern(name: str) -> str:
    """The format of a float column named `name` (fixed point by its unit: never `4e+05`)."""
    for end, pattern in FLOAT_FORMATS:
        if name.endswith(end) or (end == "mach" and "mach" in name):
            return pattern
    return "{:,.4f}"


def _generic_columns(df: pl.DataFrame, skip=()):
    out = []
    for name, dtype in df.schema.items():
        if name in skip:
            continue
        if dtype.is_float():
            pattern = float_pattern(name)
        elif dtype.is_integer():
            pattern = "{:,}"
        else:
            pattern = "{}"
        out.append((name, name, pattern))
    return tuple(out)


def _labelled(df: pl.DataFrame, key="point_id") -> pl.DataFrame:
    return df.with_columns(pl.col(key).cast(pl.String).alias("point"))


def _diagnostics(ds: SweepDataset, diag_rows: int) -> list[str]:
    """The report's solver diagnostics: counts and the first rows of the design points with a
    non-converged MRC, LRC or max-level point, and of those with a thrust-limited MRC (of
    whichever flags the dataset has)."""
    flags = [
        f
        for f in ("mrc_converged", "lrc_converged", "max_level_converged", "mrc_thrust_feasible")
        if f in ds.columns
    ]
    converged = [f for f in flags if f.endswith("_converged")]
    body = ["<h2>Solver diagnostics</h2>"]
    if not converged:
        return [*body, _left_out("No solver diagnostics", "the converged flags")]
    bad = ds.points.filter(pl.any_horizontal(~pl.col(f) for f in converged))
    limited = ds.points.filter(
        pl.col("mrc_converged") & ~pl.col("mrc_thrust_feasible")
        if {"mrc_converged", "mrc_thrust_feasible"} <= set(flags)
        else pl.lit(False)
    )
    n_bad = bad.select(pl.len()).collect().item()
    n_lim = limited.select(pl.len()).collect().item()
    diag_cols = [c for c in (*AXES, "wave_drag") if c in ds.columns]
    rating = ds.manifest.get("spec", {}).get("resolved", {}).get("rating", "mct").upper()
    names = [_SOLVED_POINT[f] for f in converged]
    which = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]
    body.append(
        f"<p id='diag-counts' data-not-converged='{n_bad}' data-thrust-limited='{n_lim}'>"
        f"{n_bad:,} design points have a non-converged {which} point "
        "(no root with M ≤ 0.999; max level is often NaN without wave drag, where thrust exceeds "
        "drag up to that bound, and above the ceiling, where thrust is below the drag at every "
        f"Mach); {n_lim:,} have an MRC that {rating} cannot sustain.</p>"
    )
    for name, sub in (("not-converged", bad), ("thrust-limited", limited)):
        rows = _labelled(sub.select("point_id", *diag_cols, *flags).head(diag_rows).collect())
        if rows.height:
            body.append(
                html_table(
                    rows,
                    _generic_columns(rows, skip=("point", "point_id")),
                    name,
                    f"{name} (first {diag_rows})",
                )
            )
    return body


def _left_out(what: str, columns: str) -> str:
    return f"<p class='note'>{what} (the spec's <code>columns</code> left out {columns}).</p>"


_SOLVED_POINT = {"mrc_converged": "MRC", "lrc_converged": "LRC", "max_level_converged": "max-level"}


def _completeness(ds: SweepDataset, total: int) -> list[str]:
    """A warning at the top of the report of a sweep that is not complete (running or killed),
    as `mrc summarize` says it; of a folder without a manifest, that it cannot tell."""
    if not ds.manifest:
        return [
            "<p class='warning' id='incomplete'>No manifest.json: whether this sweep is "
            f"complete is unknown ({total:,} design points read).</p>"
        ]
    from pipelines.summarize import incomplete_note

    note = incomplete_note(ds.manifest, total)
    if note is None:
        return []
    text = html.escape(note[0].upper() + note[1:])
    return [f"<p class='warning' id='incomplete'><strong>{text}.</strong></p>"]


def sweep_report_html(path: str | Path, top: int = 15, diag_rows: int = 50) -> str:
    """The HTML of `mrc report DIR`: inputs, summary, best designs, charts, diagnostics."""
    ds = open_dataset(path)
    frame = ds.points
    total = frame.select(pl.len()).collect().item()
    summary = sweep_summary(frame)
    best = best_designs(frame, top)
    best = None if best is None else _labelled(best)
    body = [
        "<h1>Cruise sweep report</h1>",
        *_completeness(ds, total),
        f"<p class='note'>{html.escape(str(ds.path))}: {total:,} design points; schemas: "
        f"{', '.join(ds.schema_names) or 'pipelines.schemas not available'}.</p>",
        "<h2>Inputs</h2>",
        "<details><summary>manifest.json (spec, versions, timing, chunks)</summary>"
        f"<pre>{html.escape(json.dumps(ds.manifest, indent=2, default=str))}</pre></details>",
    ]
    axis_rows = [
        {
            "axis": axis,
            "values": "; ".join(format_value(v, float_pattern(axis)) for v in ds.axis_values(axis)),
        }
        for axis in ds.axes()
    ]
    body.append(
        html_table(
            pl.DataFrame(axis_rows), (("values", "values", "{}"),), "axes", "Axes", label="axis"
        )
    )
    body += [
        "<h2>Summary</h2>",
        html_table(
            summary.with_columns(
                group=pl.concat_str(
                    [
                        pl.when(c).then(pl.lit("wave drag")).otherwise(pl.lit("no wave drag"))
                        if summary.schema[c] == pl.Boolean
                        else pl.col(c).cast(pl.String)
                        for c in summary.columns[:3]
                    ],
                    separator=" / ",
                )
            ),
            _generic_columns(summary, skip=("group",)),
            "summary",
            "Design points and diagnostics by engine / fuel law / wave drag",
            key="group",
            label="group",
        ),
        "<h2>Best designs (largest MRC range)</h2>",
        _left_out("No ranking", "mrc_range_nm")
        if best is None
        else html_table(
            best,
            tuple(c for c in BEST_COLUMNS if c[0] in best.columns),
            "best",
            f"Top {top} by MRC range",
        ),
    ]
    charts = {}
    pinned = pinned_values(ds, ("altitude_ft", "weight_lb"))
    hm = filter_frame(frame, {k: [v] for k, v in pinned.items()})
    charts["heatmap"] = heatmap_chart(hm)
    for axis in ("altitude_ft", "weight_lb", "wing_area_ft2", "sweep_deg", "bpr"):
        if axis in ds.columns and len(ds.axis_values(axis)) > 1:
            fixed = pinned_values(ds, (axis, "wave_drag"))
            sub = filter_frame(frame, {k: [v] for k, v in fixed.items()})
            charts[f"variation_{axis}"] = variation_chart(sub, axis)
            if axis in ("weight_lb", "sweep_deg"):
                charts[f"drag_{axis}"] = drag_breakdown_chart(sub, axis)
    charts = {name: chart for name, chart in charts.items() if chart is not None}
    body += [
        "<h2>Charts</h2>",
        "<p class='note'>Heat map and variation plots hold the other axes at "
        + html.escape(", ".join(f"{k} = {v}" for k, v in pinned.items()))
        + " (the reference value where swept).</p>",
        _charts_block(charts)
        if charts
        else _left_out("No charts", "the MRC Mach, range and drag breakdown"),
    ]
    if ds.econ is not None and best is not None and best.height:
        best_id = best["point_id"][0]
        econ = ds.econ.filter(pl.col("point_id") == best_id).sort("cost_index").collect()
        labels = [f"CI {format_value(c, '{:g}')}" for c in econ["cost_index"]]
        econ = econ.with_columns(point=pl.Series(labels, dtype=pl.String))
        # the point table's names, so that its status column (not converged, above M_MO…) shows
        econ = econ.rename({c: c[5:] for c in econ.columns if c.startswith("econ_")})
        unit = ds.manifest.get("spec", {}).get("resolved", {}).get("cost_index_unit")
        cols = tuple(column for column in POINT_COLUMNS if column[0] in econ.columns)
        body += [
            "<h2>ECON of the best design</h2>",
            html_table(
                econ,
                cols,
                "econ",
                "ECON by cost index"
                + (f" ({COST_INDEX_UNIT_NAMES[unit]})" if unit in COST_INDEX_UNIT_NAMES else "")
                + f", design point {best_id}",
                key="point",
            ),
        ]
    body += _diagnostics(ds, diag_rows)
    return _page("mrc sweep report", body)


def write_sweep_report(path: str | Path, out: str | Path) -> Path:
    return _write(lambda: sweep_report_html(path), out)
