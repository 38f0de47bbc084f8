import marimo

__generated_with = "0.26.0"
app = marimo.App(width="full", app_title="MRC cruise explorer")

with app.setup:
    import json
    import math
    import sys
    import time

    import marimo as mo
    import polars as pl
    from marimo._plugins.ui._core.ui_element import UIElement

    from mrc_core import builtin_aircraft
    from pipelines import report as views

    FUEL_LAW_OPTIONS = {
        "(a) TSFC0": "a",
        "(b) TSFC0·√θ": "b",
        "(c) TSFC_ref·√θ·M^n": "c",
        "(d) TSFC0·√θ·(1+M)^n": "d",
    }
    CLI_OPTIONS = {
        "aircraft": str,
        "engine": str,
        "altitude-ft": float,
        "weight-lb": float,
        "wing-area-ft2": float,
        "sweep-deg": float,
        "korn-technology-factor": float,
        "thickness-ratio": float,
        "fuel-law": str,
        "wave-drag": str,
        "no-wave-drag": str,
        "cost-index": str,
        "isa-dev-c": float,
        "reserve-fraction": float,
        "engines-operating": int,
        "rating": str,
        "json": str,
    }
    RATING_OPTIONS = {"MCT": "mct", "TOGA": "toga"}
    # command-line choices checked on their own (the engine, against the airplane, later)
    STRING_CHOICES = {
        "fuel-law": tuple(FUEL_LAW_OPTIONS.values()),
        "rating": tuple(RATING_OPTIONS.values()),
    }
    # The controls' ranges (low, high, unit): a command-line value outside its control's range
    # is refused with a message, never clamped.
    CONTROL_RANGES = {
        "altitude-ft": (5000.0, 45000.0, "ft"),
        "weight-lb": (100_000.0, 600_000.0, "lb"),
        "wing-area-ft2": (1000.0, 8000.0, "ft2"),
        "sweep-deg": (0.0, 45.0, "deg"),
        "korn-technology-factor": (0.80, 1.00, ""),
        "thickness-ratio": (0.06, 0.18, ""),
        "isa-dev-c": (-40.0, 40.0, "C"),
        "reserve-fraction": (0.0, 0.5, ""),
    }


@app.class_definition
class vega_chart(UIElement[dict, list]):
    """A Vega-Lite chart whose value is the list of `point_id`s clicked (selection `pick`).

    It feeds marimo's own `marimo-vega` front-end component a ready Vega-Lite dict, skipping
    altair's object tree (~50 ms a chart), so the explorer updates within its 100 ms budget.
    Bind it to a variable of its own (not in a dict): marimo re-runs the cells that read a UI
    element only through such a name.
    """

    _name = "marimo-vega"

    def __init__(self, spec: dict, field: str = "point_id") -> None:
        self._field = field
        super().__init__(
            component_name="marimo-vega",
            initial_value={},
            label="",
            on_change=None,
            args={
                "spec": spec,
                "chart-selection": False,
                "field-selection": False,
                "embed-options": {},
            },
        )

    def _convert_value(self, value: dict) -> list:
        picked = (value or {}).get(views.SELECTION) or {}
        keys = picked.get(self._field) or []
        if isinstance(keys, str):
            keys = [keys]
        if not keys and isinstance(picked.get("vlPoint"), dict):
            keys = [v[0] for v in picked["vlPoint"].get("or", []) if v]
        return [str(key) for key in keys]


@app.function
def rejoin_negatives(args: dict) -> dict:
    """marimo reads `--isa-dev-c -10` as two flags, {"isa-dev-c": "", "10": ""}: join them."""
    joined, previous = {}, None
    for key, value in args.items():
        try:
            number = previous is not None and joined[previous] == "" and value == ""
            number = number and float(key) >= 0.0
        except ValueError:
            number = False
        if number:
            joined[previous], previous = f"-{key}", None
        else:
            joined[key], previous = value, key
    return joined


@app.function
def cli_inputs(args: dict) -> dict:
    """Explorer inputs from `--altitude-ft 35000 …` (script mode, or `marimo run … -- …`).

    ValueError names an unknown option, a value that is not a number or one outside the range
    of its control (CONTROL_RANGES).
    """
    inputs = dict(views.DEFAULT_INPUTS)
    for key, raw in rejoin_negatives(args).items():
        if key not in CLI_OPTIONS:
            options = ", ".join(f"--{name}" for name in CLI_OPTIONS)
            raise ValueError(f"unknown option --{key} (options: {options})")
        kind = CLI_OPTIONS[key]
        value = raw[-1] if isinstance(raw, list) else raw
        if key == "json":
            continue
        if key in ("wave-drag", "no-wave-drag"):
            text = str(value).strip().lower()
            on = text in ("", "true", "1", "yes", "on")
            if text not in ("", "true", "false", "1", "0", "yes", "no", "on", "off"):
                raise ValueError(f"--{key} = {value!r} must be true or false")
            inputs["wave_drag"] = on if key == "wave-drag" else not on
            continue
        if key == "cost-index":
            inputs["cost_index"] = tuple(views.parse_cost_indices(str(value)))
            continue
        if kind is float and str(value).strip() == "":
            raise ValueError(f"--{key} needs a value (a negative one as --{key}=-5)")
        if kind is str:
            text = str(value).strip()
            choices = STRING_CHOICES.get(key)
            if choices and text.lower() not in choices:
                raise ValueError(f"--{key} = {text!r} is not one of: {', '.join(choices)}")
            inputs[key.replace("-", "_")] = text if key == "aircraft" else text.lower()
            continue
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"--{key} = {value!r} is not a number") from None
        if kind is int:
            if not number.is_integer():
                raise ValueError(f"--{key} = {value!r} is not a whole number")
            number = int(number)
        if key in CONTROL_RANGES:
            low, high, unit = CONTROL_RANGES[key]
            if not low <= number <= high:
                bounds = f"[{low:g}, {high:g}]" + (f" {unit}" if unit else "")
                raise ValueError(f"--{key} = {number:g} is outside the explorer's range {bounds}")
        inputs[key.replace("-", "_")] = number
    return inputs


@app.function
def usage() -> str:
    """What `python notebooks/explorer.py --help` prints."""
    ranges = {
        key: f" [{low:g}, {high:g}]" + (f" {unit}" if unit else "")
        for key, (low, high, unit) in CONTROL_RANGES.items()
    }
    lines = [f"  --{key}{ranges.get(key, '')}" for key in CLI_OPTIONS]
    return (
        "usage: python notebooks/explorer.py [options]   (or: marimo run notebooks/explorer.py "
        "-- [options])\nThe explorer's inputs, each as its control (ranges are the controls'):\n"
        + "\n".join(lines)
    )


@app.function
def table_json(view) -> str:
    """`--json`: the operating-point rows as strict JSON, a missing number as null (not NaN)."""
    rows = [
        {k: None if isinstance(v, float) and not math.isfinite(v) else v for k, v in row.items()}
        for row in view.table.to_dicts()
    ]
    return json.dumps(rows, default=str, allow_nan=False)


@app.function
def script_report(view) -> str:
    """The tables printed by `python notebooks/explorer.py …`."""
    return "\n\n".join(
        [
            view.description,
            views.text_table(view.table, views.POINT_COLUMNS),
            "With / without wave drag\n" + views.text_table(view.delta, views.DELTA_COLUMNS),
            "MRC by fuel law (Table 4)\n"
            + views.text_table(view.fuel_laws, views.FUEL_LAW_COLUMNS),
            f"computed in {view.elapsed_ms:.1f} ms",
        ]
    )


@app.function
def status_line(elapsed_ms: float, budget_ms: float = 100.0) -> str:
    """The small line that says how long the last update took."""
    mark = "✓" if elapsed_ms < budget_ms else "⚠ over the"
    return (
        f"Updated in {elapsed_ms:.1f} ms (tables + charts, 200-point Mach curve) "
        f"{mark} {budget_ms:.0f} ms budget"
    )


@app.function
def cruise_tables(view) -> str:
    """The explorer's three tables as HTML."""
    return (
        f"<style>{views.TABLE_CSS}</style>"
        + views.html_table(view.table, views.POINT_COLUMNS, "points", "Operating points")
        + views.html_table(
            view.delta, views.DELTA_COLUMNS, "wave-delta", "With / without wave drag"
        )
        + views.html_table(
            view.fuel_laws, views.FUEL_LAW_COLUMNS, "fuel-laws", "MRC by fuel law (Table 4)"
        )
    )


@app.function
def selection_css(point_ids) -> str:
    """A style rule that highlights the rows of `point_ids` in the operating-point tables."""
    rows = [
        f'table#{table} tr[data-point="{json.dumps(str(key))[1:-1]}"]'
        for key in point_ids
        for table in ("points", "wave-delta")
    ]
    return (",".join(rows) + "{background:#fff3bf}") if rows else ""


@app.cell(hide_code=True)
def _():
    mo.md(r"""
    # MRC cruise explorer

    Maximum-range (MRC), long-range (LRC) and economy (ECON) cruise of a transport jet with
    transonic wave drag — Wislicenus & Daidzic (2022). Defaults are the paper's reference case
    (FL330, 400,000 lb, HBPR, fuel law (d)). Click an operating point in the SAR or range chart
    to highlight it in the table.
    """)
    return


@app.cell
def _():
    # Compile/load the solver kernel before the first interaction.
    with mo.status.spinner(
        title="Loading the solver (the first run on a machine compiles it: 3–5 minutes, once)"
    ):
        warm_s = views.warm_up()
    return (warm_s,)


@app.cell
def _():
    mode = mo.app_meta().mode
    if mode == "script" and "help" in dict(mo.cli_args()):
        print(usage())
        sys.exit(0)
    try:
        start = cli_inputs(dict(mo.cli_args()))
        cli_error = None
    except ValueError as error:
        start, cli_error = dict(views.DEFAULT_INPUTS), str(error)
    return cli_error, mode, start


@app.cell
def _(cli_error, mode, warm_s):
    if mode == "script":
        if cli_error:
            print(f"error: {cli_error}", file=sys.stderr)
            sys.exit(2)
    mo.stop(mode == "script")
    mo.callout(cli_error, kind="danger") if cli_error else mo.md(
        f"<small>solver ready ({warm_s:.1f} s to load)</small>"
    )
    return


@app.cell
def _(start):
    _names = builtin_aircraft()
    aircraft_ui = mo.ui.dropdown(
        _names,
        value=start["aircraft"] if start["aircraft"] in _names else _names[0],
        label="Airplane",
    )
    aircraft_file = mo.ui.text(
        value="" if start["aircraft"] in _names else str(start["aircraft"]),
        placeholder="or a path to an airplane .toml",
        label="Airplane file",
    )
    return aircraft_file, aircraft_ui


@app.cell
def _(aircraft_file, aircraft_ui):
    aircraft_name = aircraft_file.value.strip() or aircraft_ui.value
    try:
        airplane = views.cached_aircraft(aircraft_name)
        aircraft_error = None
    except ValueError as error:
        airplane, aircraft_error = views.cached_aircraft("reference"), str(error)
        aircraft_name = "reference"
    return aircraft_error, aircraft_name, airplane


@app.cell
def _(aircraft_error, aircraft_file, aircraft_ui, airplane, start):
    # The airplane's own controls: a new airplane (or a file) resets these to its values, and
    # only these — the flight condition's controls below keep what the user set.
    _engines = sorted(airplane.engines)
    _engine = (start["engine"] or airplane.default_engine).lower()
    _engine_error = (
        None
        if _engine in _engines
        else f"engine = {start['engine']!r} is not one of this airplane's engines: "
        + ", ".join(_engines)
    )
    engine_ui = mo.ui.dropdown(
        _engines, value=_engine if _engine in _engines else airplane.default_engine, label="Engine"
    )
    _ranges = {key: (low, high) for key, (low, high, _) in CONTROL_RANGES.items()}
    area_ui = mo.ui.number(
        *_ranges["wing-area-ft2"],
        step=10,
        value=start["wing_area_ft2"] or airplane.area_ft2,
        label="Wing area (ft²)",
    )
    sweep_ui = mo.ui.slider(
        *_ranges["sweep-deg"],
        step=0.5,
        value=start["sweep_deg"] if start["sweep_deg"] is not None else airplane.sweep_deg,
        label="Sweep (°)",
        show_value=True,
    )
    korn_ui = mo.ui.slider(
        *_ranges["korn-technology-factor"],
        step=0.005,
        value=start["korn_technology_factor"] or airplane.korn_technology_factor,
        label="Korn technology factor κ_A",
        show_value=True,
    )
    tc_ui = mo.ui.slider(
        *_ranges["thickness-ratio"],
        step=0.005,
        value=start["thickness_ratio"] or airplane.thickness_ratio,
        label="Thickness ratio t/c",
        show_value=True,
    )
    # Engines operating: every count from all of them down to one (engine out, OEI).
    _count = max(engine.count for engine in airplane.engines.values())
    _operating = {
        (f"{n} of {_count} (all)" if n == _count else f"{n} of {_count} (engine out)"): n
        for n in range(_count, 0, -1)
    }
    _asked = start["engines_operating"] or _count
    engines_ui = mo.ui.dropdown(
        _operating,
        value=next((k for k, v in _operating.items() if v == _asked), None),
        label="Engines operating",
    )
    # Shown by the cell that makes them: a cell that only displayed them would re-run (and
    # re-send all the controls) on every change of any of them.
    mo.output.replace(
        mo.vstack(
            [
                mo.hstack([aircraft_ui, aircraft_file, engine_ui, engines_ui], wrap=True),
                mo.hstack([area_ui, sweep_ui, korn_ui, tc_ui], wrap=True),
                mo.callout(aircraft_error or _engine_error, kind="danger")
                if aircraft_error or _engine_error
                else mo.md(""),
            ]
        )
    )
    return area_ui, engine_ui, engines_ui, korn_ui, sweep_ui, tc_ui


@app.cell
def _(start):
    # The flight condition's controls, independent of the airplane.
    _ranges = {key: (low, high) for key, (low, high, _) in CONTROL_RANGES.items()}
    _fl_low, _fl_high = (round(ft / 100) for ft in _ranges["altitude-ft"])
    altitude_ui = mo.ui.slider(
        _fl_low,
        _fl_high,
        step=1,
        value=round(start["altitude_ft"] / 100),
        label="Flight level",
        show_value=True,
        include_input=True,
    )
    weight_ui = mo.ui.number(
        *_ranges["weight-lb"], step=1000, value=start["weight_lb"], label="Weight (lb)"
    )
    _law = {v: k for k, v in FUEL_LAW_OPTIONS.items()}.get(
        start["fuel_law"], "(d) TSFC0·√θ·(1+M)^n"
    )
    fuel_law_ui = mo.ui.dropdown(FUEL_LAW_OPTIONS, value=_law, label="Fuel law")
    wave_ui = mo.ui.switch(value=bool(start["wave_drag"]), label="Wave drag")
    _rating = {v: k for k, v in RATING_OPTIONS.items()}.get(start["rating"], "MCT")
    rating_ui = mo.ui.dropdown(RATING_OPTIONS, value=_rating, label="Max-level rating")
    ci_ui = mo.ui.text(value=", ".join(f"{c:g}" for c in start["cost_index"]), label="Cost indices")
    isa_ui = mo.ui.number(
        *_ranges["isa-dev-c"], step=1, value=start["isa_dev_c"], label="ISA deviation (°C)"
    )
    reserve_ui = mo.ui.number(
        *_ranges["reserve-fraction"],
        step=0.01,
        value=start["reserve_fraction"],
        label="Reserve fraction",
    )
    mo.output.replace(
        mo.vstack(
            [
                mo.hstack([altitude_ui, weight_ui, isa_ui, reserve_ui], wrap=True),
                mo.hstack([fuel_law_ui, wave_ui, rating_ui, ci_ui], wrap=True),
            ]
        )
    )
    return altitude_ui, ci_ui, fuel_law_ui, isa_ui, rating_ui, reserve_ui, wave_ui, weight_ui


@app.cell
def _(
    aircraft_name,
    altitude_ui,
    area_ui,
    ci_ui,
    engine_ui,
    engines_ui,
    fuel_law_ui,
    isa_ui,
    korn_ui,
    rating_ui,
    reserve_ui,
    sweep_ui,
    tc_ui,
    wave_ui,
    weight_ui,
):
    # The whole update, start to end, in one cell that every control feeds (the airplane
    # controls through the cells above): the solve, the tables and the charts (the element's
    # HTML, its Vega-Lite spec and data included) are built, then timed, then shown — the
    # tables and the status line here, the charts by the cell after the selection's.
    _started = time.perf_counter()
    _inputs = {
        "aircraft": aircraft_name,
        "engine": engine_ui.value,
        "altitude_ft": float(altitude_ui.value) * 100.0,
        "weight_lb": weight_ui.value,
        "wing_area_ft2": area_ui.value,
        "sweep_deg": sweep_ui.value,
        "korn_technology_factor": korn_ui.value,
        "thickness_ratio": tc_ui.value,
        "fuel_law": fuel_law_ui.value,
        "wave_drag": wave_ui.value,
        "cost_index": ci_ui.value,
        "isa_dev_c": isa_ui.value,
        "reserve_fraction": reserve_ui.value,
        "engines_operating": engines_ui.value,
        "rating": rating_ui.value,
    }
    try:
        for _name, _value in _inputs.items():
            if _value is None:
                raise ValueError(f"{_name}: enter a value")
        view = views.compute_view(_inputs)
        _tables = mo.Html(cruise_tables(view))
        chart = vega_chart(views.explorer_spec(view))
        _error = None
    except ValueError as _caught:
        view, chart, _error = None, None, str(_caught)
    # The charts' cell gets the element in a list, not by its name: a click in the charts (a
    # new value of `chart`) then re-runs only the selection's cell, never re-sends the charts.
    chart_list = [] if chart is None else [chart]
    update_ms = (time.perf_counter() - _started) * 1000.0
    if _error is None:
        mo.output.replace(
            mo.vstack(
                [
                    mo.md(f"**{view.description}**"),
                    mo.Html(f'<p id="status-line"><small>{status_line(update_ms)}</small></p>'),
                    _tables,
                ]
            )
        )
    else:
        mo.output.replace(mo.callout(mo.md(f"**Invalid input:** {_error}"), kind="danger"))
    return chart, chart_list, update_ms, view


@app.cell
def _(chart, view):
    # A click on a point: highlight its rows in the tables above (a style rule, so they are not
    # redrawn) and list it.
    mo.stop(chart is None or not chart.value)
    _picked = sorted(chart.value)
    _rows = view.table.filter(pl.col("point_id").is_in(_picked))
    mo.vstack(
        [
            mo.Html(f"<style>{selection_css(_picked)}</style>"),
            mo.md("**Selected point(s)** — double-click the chart to clear"),
            mo.Html(views.html_table(_rows, views.POINT_COLUMNS, "selected", "Selected")),
        ]
    )
    return


@app.cell
def _(chart_list):
    mo.vstack(chart_list)
    return


@app.cell
def _(cli_error, mode, start):
    # Script mode: `python notebooks/explorer.py --altitude-ft 35000 …` prints the tables.
    if mode == "script" and not cli_error:
        try:
            _view = views.compute_view(start)
        except ValueError as _error:
            print(f"error: {_error}", file=sys.stderr)
            sys.exit(2)
        if "json" in dict(mo.cli_args()):
            print(table_json(_view))
        else:
            print(script_report(_view))
    return


if __name__ == "__main__":
    app.run()
