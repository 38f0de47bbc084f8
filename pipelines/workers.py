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

Ctrl-C in a terminal sends SIGINT to the whole process group, the workers included. Only the
driver acts on it: its KeyboardInterrupt closes the cluster, and `mrc` prints one line and exits
with status 130 (the committed chunks are kept; rerunning the command resumes). The server is
started with SIGINT blocked, so the workers forked from it never see it (`_sigint_blocked`), and
`quiet_interrupt` keeps the shutdown that follows from logging: in the driver (its scheduler
and nannies) and, through a worker preload (`dask_setup`), in the workers. Spawned workers
(see above) are not covered: they are interrupted with the driver, as before.
"""

import logging
import multiprocessing
import os
import signal
import threading
from contextlib import contextmanager
from multiprocessing import forkserver, resource_tracker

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


@contextmanager
def _sigint_blocked():
    """SIGINT blocked in this thread while it starts the forkserver, so that the server and
    every worker forked from it keep SIGINT blocked (a signal mask survives fork and exec).

    Ctrl-C in a terminal sends SIGINT to the whole process group: the driver alone handles it
    (its KeyboardInterrupt closes the cluster; `mrc` prints one line, exit status 130), not each
    worker with a KeyboardInterrupt traceback mid-chunk. The signal is blocked rather than
    ignored because polars installs its own SIGINT handler on import (to interrupt its queries),
    over an inherited SIG_IGN; a blocked signal reaches no handler in any of the worker's threads,
    which all inherit the mask. The server's own SIG_IGN discards one left pending. The
    resource tracker is started first: starting it blocks and then *unblocks* SIGINT in the
    calling thread, which would undo the mask before the server is spawned. A SIGINT sent to the
    driver in the meantime is held, not lost: it is delivered when the mask is restored."""
    resource_tracker.ensure_running()
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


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
    with _environment(env), _sigint_blocked():
        forkserver.ensure_running()
    _server["threads"] = env["NUMBA_NUM_THREADS"]
    return "forkserver"


@contextmanager
def quiet_interrupt():
    """Around a `--workers`/`--scheduler` sweep in the main thread: on Ctrl-C the driver stops
    logging before its KeyboardInterrupt unwinds the run, so that closing the cluster under
    running chunks (cancelled tasks, workers killed after their close timeout, a scheduler gone
    before its workers' last heartbeat) prints nothing of its own; and the LocalCluster's
    workers load this module as a preload (`dask_setup`), which does the same in each worker.
    Logging stays off once interrupted: the command is ending. Where SIGINT is not Python's
    default handler (ignored under `nohup`, or an application's own) it is left alone."""
    import dask

    preload = [*dask.config.get("distributed.worker.preload", []), __name__]
    main = threading.current_thread() is threading.main_thread()
    ours = main and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with dask.config.set({"distributed.worker.preload": preload}):
        if not ours:
            yield
            return
        signal.signal(signal.SIGINT, _interrupt_quietly)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, signal.default_int_handler)


def _interrupt_quietly(signum, frame):
    logging.disable(logging.CRITICAL)
    signal.default_int_handler(signum, frame)  # raises KeyboardInterrupt


def dask_setup(worker) -> None:
    """Worker preload hook (`distributed.worker.preload`, set by `quiet_interrupt`): in a worker
    forked from the server, whose SIGINT is blocked, a thread waits for it and then turns the
    worker's logging off. The chunk in flight carries on until the driver's nanny stops the
    worker; a part is committed whole or not at all, so the dataset stays resumable. In a
    worker that does not block SIGINT (spawned, or on Windows) this does nothing."""
    if not hasattr(signal, "pthread_sigmask"):
        return
    if signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []):
        threading.Thread(target=_silence_on_sigint, name="mrc-sigint", daemon=True).start()


def _silence_on_sigint() -> None:
    signal.sigwait({signal.SIGINT})
    logging.disable(logging.CRITICAL)


def _foreign_server_running() -> bool:
    """Whether this process already has a forkserver that `start_worker_server` did not start
    (multiprocessing keeps one per process; its pid is private, hence the getattr)."""
    return getattr(forkserver._forkserver, "_forkserver_pid", None) is not None
