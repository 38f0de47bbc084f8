"""`mrc report DIR --out report.html` and `mrc report --point [point options] --out x.html`."""

import argparse
from pathlib import Path

USAGE = "mrc report DIR --out X.html, or mrc report --point [point options] --out X.html"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `mrc report`."""
    from mrc_core.cli import add_point_options

    parser.add_argument("dir", nargs="?", metavar="DIR", help="a directory written by `mrc sweep`")
    parser.add_argument("--out", required=True, metavar="HTML", help="output .html file")
    parser.add_argument("--point", action="store_true", help="report one flight condition")
    add_point_options(parser)
    parser.add_argument(
        "--cost-indices",
        default=None,
        help="ECON cost indices, e.g. '0,50,100' (default; or one with --cost-index)",
    )


def point_options() -> list[tuple[str, str, object]]:
    """(dest, option, default) of every option only a point report uses: those of
    `mrc_core.cli.add_point_options` (read from a parser they are added to, so that an option
    added there is covered here too) and --cost-indices."""
    from mrc_core.cli import add_point_options

    probe = argparse.ArgumentParser(add_help=False)
    add_point_options(probe)
    point_dests = {a.dest for a in probe._actions} | {"cost_indices"}
    full = argparse.ArgumentParser(add_help=False)
    add_arguments(full)
    return [
        (a.dest, a.option_strings[0], full.get_default(a.dest))
        for a in full._actions
        if a.dest in point_dests
    ]


def given_point_options(args) -> list[str]:
    """The point-only options whose parsed value is not the parser's default, as given (e.g.
    `--altitude-ft 20000`, `--no-wave-drag`)."""
    given = []
    for dest, flag, default in point_options():
        value = getattr(args, dest, default)
        if value != default:
            shown = f"{value:g}" if isinstance(value, float) else str(value)
            given.append(flag if isinstance(value, bool) else f"{flag} {shown}")
    return given


def run_report(args) -> int:
    from . import report

    if args.point and args.dir is not None:
        raise ValueError(
            f"give either a sweep DIR or --point, not both (DIR = {args.dir!r} and --point); "
            f"usage: {USAGE}"
        )
    if not args.point and args.dir is None:
        raise ValueError(f"nothing to report: give a sweep DIR or --point; usage: {USAGE}")
    report.check_out(args.out, "--out")
    if args.point:
        from mrc_core.cli import point_inputs

        if args.mach is not None:
            raise ValueError("--mach is not part of the point report; use mrc point --mach")
        if args.cost_indices is not None and args.cost_index is not None:
            raise ValueError(
                f"give either --cost-index ({args.cost_index:g}) or --cost-indices "
                f"({args.cost_indices!r}), not both"
            )
        inputs = point_inputs(args)
        inputs.pop("mach")
        if args.cost_indices is not None:
            inputs["cost_index"] = report.parse_cost_indices(args.cost_indices)
        elif args.cost_index is not None:
            inputs["cost_index"] = [args.cost_index]
        else:
            inputs.pop("cost_index", None)
        out = report.write_point_report(inputs, args.out)
    else:
        given = given_point_options(args)
        if given:
            one = len(given) == 1
            raise ValueError(
                f"{', '.join(given)} {'is a point option' if one else 'are point options'}, not "
                f"used by a sweep report (DIR = {args.dir!r}): drop {'it' if one else 'them'}, "
                "or report one condition with mrc report --point"
            )
        if not Path(args.dir).is_dir():
            raise ValueError(f"DIR = {args.dir!r} is not a directory written by `mrc sweep`")
        out = report.write_sweep_report(args.dir, args.out)
    print(f"wrote {out}")
    return 0


def register(subparsers) -> None:
    """Add the report subcommand to the `mrc` argument parser."""
    parser = subparsers.add_parser(
        "report",
        help="self-contained HTML report of a sweep DIR or (--point) one condition",
        description=(
            "Write one HTML file (inline SVG charts, no JavaScript, renders offline): "
            "inputs, cruise tables, charts and solver diagnostics. The point options go with "
            "--point only; --mach is mrc point's."
        ),
    )
    add_arguments(parser)
    parser.set_defaults(func=run_report)
