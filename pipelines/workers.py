"""How `mrc sweep --workers N` starts its LocalCluster's worker processes.

A spawned Dask worker imports `distributed`, numba, polars, pandera and this package before it
runs its first chunk: ≈ 1.1 s of CPU per worker, on the same two cores the driver is importing
the same stack on. Where the platform has it, the workers are instead forked from a
multiprocessing *forkserver* that has imported `distributed` and the model kernels' modules
once (`WORKER_MODULES`). `mrc sweep` starts the server as soon as its arguments are parsed, so
its imports run beside the driver's own; a 10 M-point four-column study on two workers went
from 12.0 s to ≈ 10 s.

What the server may hold is limited by what survives a fork:
- no kernel is run or even loaded from numba's cache there: loading a parallel kernel starts
  GNU OpenMP (numba's threading layer here), and a child forked after that aborts ("fork()
  called from a process already using GNU OpenMP");
- polars (and pandera, which imports it) is left to the workers: importing it starts its
  allocator's background threads, which a fork does not carry, and workers forked with it held
  125–170 MB more memory each.

The server is started with the environment the workers need (numba's and polars' thread counts:
the machine's cores shared among the workers), because numba reads its thread count on import.
A later LocalCluster in the same process that needs another thread count spawns its workers,
and so does one in a process where something else already started the forkserver (without
these imports and thread counts, which a running server cannot be given).
"""

import multiprocessing
import os
from contextlib import contextmanager
from multiprocessing import forkserver

WORKER_MODULES = (
    "distributed",
    "mrc_core.cruise",
    "mrc_core.kernel",
    "mrc_core.fields_kernel",
    "mrc_core.envelope_kernel",
)
_server = {}  # "threads": the per-worker thread count the running server was started with


def worker_env(workers: int) -> dict[str, str]:
    """Environment of a LocalCluster worker: the machine's cores shared among `workers`."""
    threads = str(max(1, (os.cpu_count() or 1) // max(1, workers)))
    return {
        "NUMBA_NUM_THREADS": threads,
        "POLARS_MAX_THREADS": threads,
        "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "PASSIVE"),
    }


@contextmanager
def _environment(values: dict[str, str]):
    saved = {name: os.environ.get(name) for name in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def start_worker_server(workers: int) -> str:
    """Start (once per process) the forkserver LocalCluster workers are forked from, with the
    sweep's imports preloaded; returns the multiprocessing start method the workers should use:
    "forkserver", or "spawn" where the platform has no forkserver or the running server was
    started for another thread count."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    env = worker_env(workers)
    if _server:
        return "forkserver" if _server["threads"] == env["NUMBA_NUM_THREADS"] else "spawn"
    if _foreign_server_running():
        return "spawn"
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(WORKER_MODULES))
    with _environment(env):
        forkserver.ensure_running()
    _server["threads"] = env["NUMBA_NUM_THREADS"]
    return "forkserver"


def _foreign_server_running() -> bool:
    """Whether this process already has a forkserver that `start_worker_server` did not start
    (multiprocessing keeps one per process; its pid is private, hence the getattr)."""
    return getattr(forkserver._forkserver, "_forkserver_pid", None) is not None
