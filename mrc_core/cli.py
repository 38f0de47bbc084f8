"""The `mrc` command line: `mrc point`, `mrc critical-mach`, and the pipeline's subcommands.

Bad input exits with status 2 and one `error:` line naming the field, the value and the valid
range; no traceback reaches the user.
"""

import argparse
import gc
import json
import re
import sys

import numpy as np

from . import __version__
from .critical_mach import critical_mach_from_cp
from .cruise import cruise_points, max_level_absent_cause

TABLE_COLUMNS = (
    ("mach", "Mach", "{:.4f}"),
    ("tas_kt", "TAS kt", "{:.1f}"),
    ("sar_nm_per_1000lb", "SAR nm/klb", "{:.2f}"),
    ("range_nm", "range nm", "{:,.0f}"),
    ("fuel_flow_lb_per_h", "FF lb/h", "{:,.0f}"),
    ("cl", "C_L", "{:.4f}"),
    ("cd", "C_D", "{:.5f}"),
    ("wave_drag_fraction", "C_Dw/C_D", "{:.2%}"),
    ("mach_cr", "M_CR", "{:.4f}"),
    ("mach_dd", "M_DD", "{:.4f}"),
    ("thrust_margin_lb", "margin lb", "{:,.0f}"),
)
POINT_LABELS = {
    "mrc": "MRC",
    "lrc": "LRC",
    "econ": "ECON",
    "md": "M_MD",
    "max_level": "max level",
    "at_mach": "at Mach",
}


class ArgumentError(ValueError):
    """A command-line usage error (reported like any bad input, with exit status 2)."""


class Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse takes "-1e-9" for an option (its pattern has no exponent); accept it as a value
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$", re.I)

    def error(self, message):
        raise ArgumentError(message)


def add_point_options(parser: argparse.ArgumentParser) -> None:
    """The flight-condition options shared by `mrc point` and `mrc report --point`."""
    parser.add_argument("--aircraft", default="reference", help="built-in name or TOML path")
    parser.add_argument("--engine", default=None, help="engine name (hbpr, uhbpr)")
    parser.add_argument("--altitude-ft", type=float, default=33000.0)
    parser.add_argument("--weight-lb", type=float, default=400000.0)
    parser.add_argument("--wing-area-ft2", type=float, default=None)
    parser.add_argument("--sweep-deg", type=float, default=None)
    parser.add_argument("--korn-technology-factor", type=float, default=None, help="κ_A, eq 12")
    parser.add_argument("--thickness-ratio", type=float, default=None, help="t/c, eq 12")
    parser.add_argument("--fuel-law", default="d", type=str.lower, help="a, b, c or d (eq 25)")
    parser.add_argument("--no-wave-drag", action="store_true", help="drop Lock wave drag")
    parser.add_argument("--cost-index", type=float, default=None, help="Boeing CI, 0-999")
    parser.add_argument(
        "--cost-index-unit", type=str.lower, default=None, help="boeing (default) or airbus"
    )
    parser.add_argument("--mach", type=float, default=None, help="also evaluate this Mach")
    parser.add_argument("--isa-dev-c", type=float, default=0.0)
    parser.add_argument("--fuel-lb", type=float, default=None)
    parser.add_argument("--reserve-fraction", type=float, default=0.10)
    parser.add_argument("--engines-operating", type=int, default=None, help="AEO by default")
    parser.add_argument(
        "--rating", default="mct", type=str.lower, help="thrust rating for max level: mct, toga"
    )


def point_inputs(args) -> dict:
    """`cruise_points` keyword arguments from parsed point options."""
    return {
        "aircraft": args.aircraft,
        "engine": args.engine,
        "altitude_ft": args.altitude_ft,
        "weight_lb": args.weight_lb,
        "wing_area_ft2": args.wing_area_ft2,
        "sweep_deg": args.sweep_deg,
        "korn_technology_factor": args.korn_technology_factor,
        "thickness_ratio": args.thickness_ratio,
        "fuel_law": args.fuel_law,
        "wave_drag": not args.no_wave_drag,
        "cost_index": args.cost_index,
        "cost_index_unit": args.cost_index_unit or "boeing",
        "mach": args.mach,
        "isa_dev_c": args.isa_dev_c,
        "fuel_lb": args.fuel_lb,
        "reserve_fraction": args.reserve_fraction,
        "engines_operating": args.engines_operating,
        "rating": args.rating,
    }


def format_value(value, pattern: str) -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "—"
    text = pattern.format(value)
    digits = text.strip("-").replace(",", "").rstrip("%")
    return text[1:] if text.startswith("-") and float(digits) == 0.0 else text


def point_table(point: dict) -> str:
    """A fixed-width table of the operating points of one condition."""
    header = ["point"] + [label for _, label, _ in TABLE_COLUMNS]
    header += ["feasible", "> M_MO", "conv", "iter"]
    rows = [header]
    for name, fields in point.items():
        row = [POINT_LABELS[name]]
        row += [format_value(fields[key], pattern) for key, _, pattern in TABLE_COLUMNS]
        feasible = fields["thrust_feasible"] and fields["converged"]
        above = fields["above_mmo"] and fields["converged"]
        row += ["yes" if feasible else "NO", "YES" if above else "no"]
        row.append("yes" if fields["converged"] else "NO")
        row.append(str(fields["iterations"]))
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = ["  ".join(cell.rjust(w) for cell, w in zip(r, widths, strict=True)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def describe(args, result) -> str:
    cond = result.conditions
    wave = "with" if not args.no_wave_drag else "without"
    return (
        f"{cond.aircraft.name} / {cond.engine.name.upper()} x{cond.engines_operating} "
        f"{args.rating.upper()}, "
        f"{args.altitude_ft:,.0f} ft ISA{args.isa_dev_c:+g} C, {args.weight_lb:,.0f} lb, "
        f"fuel law ({args.fuel_law}), {wave} wave drag"
        + (
            f", CI {args.cost_index:g} ({args.cost_index_unit or 'boeing'})"
            if args.cost_index is not None
            else ""
        )
    )


def run_point(args) -> int:
    if args.pretty and not args.json:
        raise ArgumentError("--pretty indents the JSON: give --json too")
    if args.cost_index_unit is not None and args.cost_index is None:
        raise ArgumentError(f"--cost-index-unit {args.cost_index_unit} needs --cost-index")
    result = cruise_points(**point_inputs(args))
    point = result.point()
    if args.json:
        print(json.dumps(point, indent=2 if args.pretty else None))
    else:
        print(describe(args, result))
        print(point_table(point))
        for note in unconverged_notes(point):
            print(note)
    return 0


def unconverged_notes(point: dict) -> list[str]:
    """Why a point shows no numbers. No max level has three causes (`max_level_absent_cause`):
    M_MD itself has no root; thrust is below the drag at every Mach (the max level is searched
    below M_MD too): no level flight at this altitude and weight with these engines and rating;
    or thrust still exceeds the drag at M 0.999 (the model's range)."""
    names = [name for name, fields in point.items() if not fields["converged"]]
    others = [POINT_LABELS[name] for name in names if name != "max_level"]
    notes = []
    if others:
        notes.append(
            "not converged (no root with M <= 0.999 in the model's range): " + ", ".join(others)
        )
    if "max_level" in names:
        md = point["md"]
        cause = max_level_absent_cause(md)
        if cause == "no M_MD":
            notes.append(
                "no max level: M_MD has no root in the model's range (M <= 0.999), so the max "
                "level is not searched"
            )
        elif cause == "no level flight":
            notes.append(
                f"no max level: thrust is below the drag at every Mach (margin at M_MD "
                f"{md['thrust_margin_lb']:,.0f} lb): no level flight at this altitude and weight"
            )
        else:
            notes.append("no max level: thrust exceeds the drag up to M 0.999, the model's range")
    return notes


def run_critical_mach(args) -> int:
    result = critical_mach_from_cp(args.cp_inc, args.sweep_deg)
    values = {
        "mach_cr_normal": float(result.mach_cr_normal),
        "mach_cr": float(result.mach_cr),
        "cp_compressible": float(result.cp_compressible),
    }
    if args.json:
        print(json.dumps(values))
    else:
        for name, value in values.items():
            print(f"{name:>16}  {value:.7f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="mrc", description="Cruise performance with transonic wave drag")
    parser.add_argument("--version", action="version", version=f"mrc {__version__}")
    commands = parser.add_subparsers(
        dest="command", parser_class=Parser, required=True, metavar="COMMAND"
    )
    point = commands.add_parser("point", help="MRC/LRC/ECON/M_MD/max-level for one condition")
    add_point_options(point)
    point.add_argument("--json", action="store_true", help="print one JSON object")
    point.add_argument("--pretty", action="store_true", help="indent the JSON")
    point.set_defaults(func=run_point)
    critical = commands.add_parser("critical-mach", help="critical Mach from C_p and sweep (eq 13)")
    critical.add_argument("--cp-inc", type=float, required=True)
    critical.add_argument("--sweep-deg", type=float, default=0.0)
    critical.add_argument("--json", action="store_true")
    critical.set_defaults(func=run_critical_mach)
    from pipelines import cli as pipeline_cli
    from pipelines import report_cli

    pipeline_cli.register(commands)
    report_cli.register(commands)
    return parser


COMPILE_NOTICE = (
    "mrc: compiling the numba kernels (the first run on this machine, or after an update of "
    "mrc_core; 3-5 minutes, once: numba caches them on disk) ..."
)
_registered: list = []  # the compile listener, once registered


def announce_compiles() -> None:
    """Say once, on stderr, when numba compiles a kernel: a first run on a machine otherwise
    waits minutes without a word. Loads from numba's on-disk cache fire no compile event."""
    if _registered:
        return
    try:
        from numba.core import event
    except ImportError:  # the numpy path compiles nothing
        return

    class CompileNotice(event.Listener):
        shown = False

        def on_start(self, ev) -> None:
            if not self.shown:
                self.shown = True
                print(COMPILE_NOTICE, file=sys.stderr, flush=True)

        def on_end(self, ev) -> None:
            pass

    _registered.append(CompileNotice())
    event.register("numba:compile", _registered[0])


def dispatch(parser: argparse.ArgumentParser, argv=None) -> int:
    """Parse `argv` and run the chosen command: `error: <message>` on stderr and exit status 2
    for bad input (a ValueError), the compile notice first for commands that run a kernel
    (not with --quiet). Shared by `mrc` and `python -m pipelines.cli`."""
    if not (sys.argv[1:] if argv is None else argv):  # a bare `mrc`: what it can do
        print(parser.format_help(), file=sys.stderr, end="")
        return 2
    try:
        args = parser.parse_args(argv)
        if args.command != "critical-mach" and not getattr(args, "quiet", False):
            announce_compiles()
        return args.func(args)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def main(argv=None) -> int:
    return dispatch(build_parser(), argv)


def run(entry=None) -> None:
    """Console entry point: `entry` (default `main`), then exit. The objects that numba, polars
    and pandera have loaded are frozen first (gc.freeze), so that the interpreter's last
    garbage collection does not walk them: about 0.2 s off every command."""
    status = (entry or main)()
    gc.freeze()
    sys.exit(status)


if __name__ == "__main__":
    run()
