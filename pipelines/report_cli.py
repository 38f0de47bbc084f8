"""`mrc report` (owned by the reporting work)."""


def register(subparsers) -> None:
    """Add the report subcommand to the `mrc` argument parser."""
