"""`mrc sweep` and `mrc summarize` (owned by the sweep pipeline).

`register(subparsers)` is called by `mrc_core.cli`; `python -m pipelines.cli` runs the two
subcommands alone (same error handling: `error: <message>` on stderr, exit status 2).
"""

import argparse
import sys
from contextlib import nullcontext

from mrc_core.cruise import BACKENDS


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _quiet_interrupt():
    """Ctrl-C during a Dask sweep: one line, as in-process (see `pipelines.workers`)."""
    from .workers import quiet_interrupt

    return quiet_interrupt()


def run_sweep_command(args) -> int:
    in_process = not (args.workers or args.scheduler)
    if args.workers:  # before the imports below: the server imports the stack beside them
        from .workers import start_worker_server

        start_worker_server(args.workers)
    if in_process:  # this process is the sweep's own (see `pipelines.memory`)
        from .memory import keep_polars_freed_memory, reuse_freed_memory

        keep_polars_freed_memory()  # before .sweep imports polars
        reuse_freed_memory()
    from .sweep import run_sweep

    try:
        with nullcontext() if in_process else _quiet_interrupt():
            run_sweep(
                args.spec,
                args.out,
                workers=args.workers,
                scheduler=args.scheduler,
                chunk_size=args.chunk_size,
                backend=args.backend,
                force=args.force,
                quiet=args.quiet,
            )
    except ValueError:
        raise  # bad input: `error: ...`, exit status 2
    except Exception as error:  # noqa: BLE001 - a failed run is reported, not a traceback
        print(
            f"error: sweep stopped: {type(error).__name__}: {error}; committed chunks are kept, "
            "rerun the same command to resume",
            file=sys.stderr,
        )
        return 1
    return 0


def run_summarize_command(args) -> int:
    from .summarize import run_summarize

    return run_summarize(args)


def register(subparsers) -> None:
    """Add the pipeline's subcommands to the `mrc` argument parser."""
    sweep = subparsers.add_parser(
        "sweep",
        help="run a factorial design study from a TOML spec into a parquet dataset",
        description="Run (or resume) the study of SPEC into DIR/points/, DIR/econ/ and "
        "DIR/manifest.json. Rerunning with the same spec finishes an interrupted sweep.",
    )
    sweep.add_argument("spec", help="study spec (TOML), e.g. pipelines/specs/fig05_altitude.toml")
    sweep.add_argument("--out", required=True, metavar="DIR", help="output dataset directory")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="run chunks on a local Dask cluster of N worker processes",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run chunks on an existing Dask cluster (e.g. tcp://10.0.0.5:8786)",
    )
    sweep.add_argument(
        "--chunk-size",
        type=_positive_int,
        default=None,
        metavar="ROWS",
        help="design points per part file (default: the spec's chunk_size, or 393216 or fewer "
        "to fit the memory)",
    )
    sweep.add_argument("--backend", choices=BACKENDS, default="auto", help="solver backend")
    sweep.add_argument(
        "--force", action="store_true", help="run even if the dataset may not fit on the disk"
    )
    sweep.add_argument("--quiet", action="store_true", help="no progress bar or summary line")
    sweep.set_defaults(func=run_sweep_command)

    summarize = subparsers.add_parser(
        "summarize",
        help="best design per group by range and by SAR, from a sweep dataset",
        description="Per group of --by columns, the design point with the largest range and "
        "the one with the largest SAR (lazy polars queries; the dataset is not loaded).",
    )
    summarize.add_argument("dir", metavar="DIR", help="a directory written by `mrc sweep`")
    summarize.add_argument(
        "--by",
        default="engine,fuel_law",
        help="comma-separated group columns (default: %(default)s)",
    )
    summarize.add_argument(
        "--point",
        default="mrc",
        choices=("mrc", "lrc", "max_level"),
        help="operating point whose range/SAR is compared (default: mrc)",
    )
    summarize.add_argument(
        "--feasible",
        action="store_true",
        help="only points with thrust for the speed and not above M_MO",
    )
    summarize.add_argument("--json", action="store_true", help="print a JSON list of rows")
    summarize.set_defaults(func=run_summarize_command)


def main(argv=None) -> int:
    from mrc_core.cli import Parser, dispatch

    parser = Parser(prog="mrc")
    register(parser.add_subparsers(dest="command", parser_class=Parser, required=True))
    return dispatch(parser, argv)


if __name__ == "__main__":
    from mrc_core.cli import run

    run(main)
