import subprocess
import sys

import pytest


@pytest.fixture
def run_mrc():
    """Run the `mrc` command line in a subprocess; returns CompletedProcess (text)."""

    def run(*args, check=False):
        return subprocess.run(
            [sys.executable, "-m", "mrc_core.cli", *map(str, args)],
            capture_output=True,
            text=True,
            check=check,
            timeout=300,
        )

    return run
