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


@pytest.fixture(scope="session", autouse=True)
def compiled_kernel():
    """Compile (or load from numba's cache) the fused kernel once, before any test or
    subprocess needs it, so no subprocess pays the first compile inside its timeout."""
    from mrc_core.cruise import resolve_backend

    if resolve_backend("auto") == "numba":
        from mrc_core.kernel import warm_up

        warm_up()
