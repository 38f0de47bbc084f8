"""`mrc sweep` and `mrc summarize` (owned by the sweep pipeline)."""


def register(subparsers) -> None:
    """Add the pipeline's subcommands to the `mrc` argument parser."""
