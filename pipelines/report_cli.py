"""`mrc report DIR --out report.html` and `mrc report --point [point options] --out x.html`."""

from pathlib import Path


def run_report(args) -> int:
    from . import report

    if args.point == (args.dir is not None):
        raise ValueError("give either a sweep DIR or --point (with point options), not both")
    if args.point:
        from mrc_core.cli import point_inputs

        inputs = point_inputs(args)
        for key in ("mach", "cost_index_unit"):
            inputs.pop(key, None)
        if args.cost_indices is not None:
            inputs["cost_index"] = report.parse_cost_indices(args.cost_indices)
        elif args.cost_index is not None:
            inputs["cost_index"] = [args.cost_index]
        else:
            inputs.pop("cost_index", None)
        out = report.write_point_report(inputs, args.out)
    else:
        if not Path(args.dir).is_dir():
            raise ValueError(f"DIR = {args.dir!r} is not a directory written by `mrc sweep`")
        out = report.write_sweep_report(args.dir, args.out)
    print(f"wrote {out}")
    return 0


def register(subparsers) -> None:
    """Add the report subcommand to the `mrc` argument parser."""
    from mrc_core.cli import add_point_options

    parser = subparsers.add_parser(
        "report",
        help="self-contained HTML report of a sweep DIR or (--point) one condition",
        description=(
            "Write one HTML file (inline SVG charts, no JavaScript, renders offline): "
            "inputs, cruise tables, charts and solver diagnostics."
        ),
    )
    parser.add_argument("dir", nargs="?", metavar="DIR", help="a directory written by `mrc sweep`")
    parser.add_argument("--out", required=True, metavar="HTML", help="output .html file")
    parser.add_argument("--point", action="store_true", help="report one flight condition")
    add_point_options(parser)
    parser.add_argument(
        "--cost-indices", default=None, help="ECON cost indices, e.g. '0,50,100' (default)"
    )
    parser.set_defaults(func=run_report)
