import marimo

__generated_with = "0.26.0"
app = marimo.App(width="full", app_title="MRC sweep browser")

with app.setup:
    from pathlib import Path

    import marimo as mo
    import polars as pl

    from pipelines import report as views

    VALUE_COLUMNS = (
        "mrc_range_nm",
        "mrc_mach",
        "mrc_sar_nm_per_1000lb",
        "mrc_wave_drag_fraction",
        "lrc_mach",
        "lrc_range_nm",
        "max_level_mach",
    )


@app.function
def axis_label(value) -> str:
    """A filter's label for an axis value: 300,000 (not 300000.0), wave drag 'on'/'off'."""
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:,.0f}" if value.is_integer() else f"{value:g}"
    return str(value)


@app.function
def axis_selection(ds, chosen: dict) -> dict:
    """Multiselect labels (strings) → typed axis values for `views.filter_frame`."""
    out = {}
    for axis, labels in chosen.items():
        if not labels:
            continue
        by_label = {axis_label(v): v for v in ds.axis_values(axis)}
        out[axis] = [by_label[label] for label in labels if label in by_label]
    return out


@app.function
def browse(path, chosen: dict, x: str, y: str, value: str, axis: str, top: int = 20) -> dict:
    """Everything the browser shows for one filter state (importable for tests)."""
    ds = views.open_dataset(path)
    frame = views.filter_frame(ds.points, axis_selection(ds, chosen))
    rows = frame.select(pl.len()).collect().item()
    ranked = value if value and value.endswith("range_nm") else "mrc_range_nm"
    return {
        "dataset": ds,
        "rows": rows,
        "best": views.best_designs(frame, top, by=ranked),  # None without that column
        "heatmap": views.heatmap_chart(frame, x, y, value),
        "variation": views.variation_chart(frame, axis),
        "drag": views.drag_breakdown_chart(frame, axis),
        "summary": views.sweep_summary(frame),
    }


@app.cell(hide_code=True)
def _():
    mo.md(r"""
    # MRC sweep browser

    Opens a dataset written by `mrc sweep SPEC.toml --out DIR` (`marimo run notebooks/sweeps.py
    -- --dataset DIR`, or type/pick the folder below), validates it with `pipelines.schemas`,
    and reads it lazily: filters are pushed into the parquet scan and only aggregates are
    collected, so a 10-million-row study stays responsive.
    """)
    return


@app.function
def script_summary(path: str) -> str:
    """What `python notebooks/sweeps.py --dataset DIR` prints: the browser's summary table."""
    from pipelines.summarize import incomplete_note

    ds = views.open_dataset(path)
    rows = ds.points.select(pl.len()).collect().item()
    note = incomplete_note(ds.manifest, rows)
    title = f"{path}: {rows:,} design points" + (f" ({note})" if note else "")
    with pl.Config(tbl_rows=-1, tbl_cols=-1, tbl_width_chars=200):
        return f"{title}\n{views.sweep_summary(ds.points)}"


@app.cell
def _():
    # Script mode (`python notebooks/sweeps.py --dataset DIR`): the summary as text, no app.
    if mo.app_meta().mode == "script":
        import sys

        _dataset = mo.cli_args().get("dataset")
        try:
            if not _dataset:
                raise ValueError(
                    "give --dataset DIR (a directory written by mrc sweep); the app is "
                    "`marimo run notebooks/sweeps.py -- --dataset DIR`"
                )
            print(script_summary(str(_dataset)))
        except ValueError as _error:
            print(f"error: {_error}", file=sys.stderr)
            sys.exit(2)
        sys.exit(0)
    return


@app.cell
def _():
    _arg = mo.cli_args().get("dataset") or ""
    path_ui = mo.ui.text(value=str(_arg), label="Dataset folder", full_width=True)
    picker = mo.ui.file_browser(
        initial_path=Path.cwd(), selection_mode="directory", multiple=False, label="or pick it"
    )
    mo.vstack([path_ui, mo.accordion({"Browse…": picker})])
    return path_ui, picker


@app.cell
def _(path_ui, picker):
    _picked = picker.value[0].path if picker.value else None
    dataset_path = str(_picked or path_ui.value).strip()
    mo.stop(not dataset_path, mo.md("*Give a dataset folder to start.*"))
    try:
        ds = views.open_dataset(dataset_path)
        open_error = None
    except ValueError as _error:
        ds, open_error = None, str(_error)
    mo.stop(open_error is not None, mo.callout(open_error, kind="danger"))
    mo.md(
        f"**{dataset_path}** — {ds.points.select(pl.len()).collect().item():,} design points; "
        f"validated against {', '.join(ds.schema_names) or 'no schema'}"
    )
    return dataset_path, ds


@app.cell
def _(ds):
    filters = mo.ui.dictionary(
        {
            axis: mo.ui.multiselect([axis_label(v) for v in ds.axis_values(axis)], label=axis)
            for axis in ds.axes()
        }
    )
    _numeric = [a for a in ds.axes() if a not in ("engine", "fuel_law", "wave_drag")]
    x_ui = mo.ui.dropdown(_numeric, value=_numeric[0], label="heat map x")
    # the heat map needs two different axes (x = y draws none)
    y_ui = mo.ui.dropdown(_numeric, value=_numeric[min(1, len(_numeric) - 1)], label="heat map y")
    _values = [c for c in VALUE_COLUMNS if c in ds.columns]  # the spec's `columns` kept these
    value_ui = mo.ui.dropdown(_values, value=_values[0] if _values else None, label="value")
    axis_ui = mo.ui.dropdown(_numeric, value=_numeric[0], label="variation axis")
    mo.vstack(
        [
            mo.md(
                "**Filter** (empty = all values; the charts average over every axis left "
                "with more than one value, the variation plots apart from wave drag)"
            ),
            mo.hstack(list(filters.elements.values()), wrap=True),
            mo.hstack([x_ui, y_ui, value_ui, axis_ui], wrap=True),
        ]
    )
    return axis_ui, filters, value_ui, x_ui, y_ui


@app.cell
def _(axis_ui, dataset_path, filters, value_ui, x_ui, y_ui):
    shown = browse(
        dataset_path, filters.value, x_ui.value, y_ui.value, value_ui.value, axis_ui.value
    )
    mo.stop(
        shown["rows"] == 0,
        mo.md("**No design point matches the filter**: widen it (an empty filter is all values)."),
    )
    _charts = [shown[k] for k in ("heatmap", "variation", "drag") if shown[k] is not None]
    _missing = mo.md("*(not in this dataset: the spec's `columns` left it out)*")
    mo.vstack(
        [
            mo.md(f"{shown['rows']:,} design points match the filter."),
            mo.hstack(_charts, wrap=True) if _charts else _missing,
            mo.md("**Best designs** (largest range)"),
            _missing
            if shown["best"] is None
            else mo.ui.table(shown["best"], selection=None, page_size=10),
            mo.md("**Summary and solver diagnostics**"),
            mo.ui.table(shown["summary"], selection=None),
        ]
    )
    return


if __name__ == "__main__":
    app.run()
