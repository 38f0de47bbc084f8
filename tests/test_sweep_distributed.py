"""Resume after SIGKILL, and the Dask paths (LocalCluster, external scheduler, killed worker)."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from test_sweep_support import REPO, assert_same_dataset, part_files, write_spec

from pipelines.sweep import run_sweep

# 2 engines x 2 laws x 2 wave x 30 weights = 240 points
SPEC = """
[axes]
weight_lb = { start = 300000, stop = 445000, step = 5000 }
engine = ["hbpr", "uhbpr"]
fuel_law = ["d", "b"]
wave_drag = [true, false]
cost_index = [0, 60]
"""
CHUNK = 4
N_CHUNKS = 64  # per (engine, law, drag model): 30 points in chunks of 4 -> 8


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference")
    spec = write_spec(folder, SPEC)
    out = folder / "out"
    run_sweep(spec, out, chunk_size=CHUNK, backend="numpy")
    return spec, out


def _committed(out) -> int:
    return sum(1 for p in part_files(out) if p.startswith("points/") and p.endswith(".parquet"))


def test_sigkill_then_resume_gives_the_same_dataset(reference, tmp_path):
    spec, expected = reference
    out = tmp_path / "out"
    args = [sys.executable, "-m", "pipelines.cli", "sweep", str(spec), "--out", str(out)]
    args += ["--chunk-size", str(CHUNK), "--backend", "numpy", "--quiet"]
    proc = subprocess.Popen(args, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 120
        while _committed(out) < 5 and time.time() < deadline and proc.poll() is None:
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    killed_at = _committed(out)
    assert 5 <= killed_at < N_CHUNKS, "the run was not interrupted part-way"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "running"
    assert_resume_completes(args, out, expected, killed_at)


def assert_resume_completes(args, out, expected, committed: int) -> None:
    """Rerunning the command finishes the dataset, skips the `committed` chunks, and gives the
    uninterrupted run's dataset."""
    done = subprocess.run(args, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "complete"
    assert manifest["timing"]["runs"][-1]["chunks_skipped"] >= committed
    assert_same_dataset(out, expected)


def _session_processes(sid: int) -> list[int]:
    """The live processes of session `sid` (zombies awaiting their reaping aside)."""
    import psutil

    alive = []
    for process in psutil.process_iter(["status"]):
        if process.info["status"] == psutil.STATUS_ZOMBIE:
            continue
        try:
            if os.getsid(process.pid) == sid:
                alive.append(process.pid)
        except OSError:  # gone meanwhile
            continue
    return alive


def test_ctrl_c_with_workers_prints_one_line_and_resumes(reference, tmp_path):
    """Ctrl-C in a terminal sends SIGINT to the sweep's whole process group, its forkserver and
    Dask workers included. Only the driver reports it, as in-process ("interrupted", status
    130): no worker traceback, no distributed log line, no process left; rerunning resumes."""
    spec, expected = reference
    out = tmp_path / "out"
    args = [sys.executable, "-m", "pipelines.cli", "sweep", str(spec), "--out", str(out)]
    args += ["--workers", "2", "--chunk-size", str(CHUNK), "--backend", "numpy"]
    # the sweep gets Python's KeyboardInterrupt handler even where the tests run with SIGINT
    # ignored (a background job of a non-interactive shell): exec resets a handled signal
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen(
            args,
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
    finally:
        signal.signal(signal.SIGINT, previous)
    try:
        deadline = time.time() + 120
        while _committed(out) < 1 and time.time() < deadline and proc.poll() is None:
            time.sleep(0.01)
        assert proc.poll() is None, f"the sweep ended before Ctrl-C: {proc.stderr.read()}"
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    lines = stderr.splitlines()
    assert len(lines) <= 2 and lines[-1] == "interrupted", stderr  # after the "sweep: ..." line
    interrupted_at = _committed(out)
    assert 1 <= interrupted_at < N_CHUNKS, "the run was not interrupted part-way"
    deadline = time.time() + 10
    while _session_processes(proc.pid) and time.time() < deadline:
        time.sleep(0.1)
    assert _session_processes(proc.pid) == [], "processes of the sweep outlived it"
    assert_resume_completes(args, out, expected, interrupted_at)


def _local_cluster():
    from distributed import LocalCluster

    return LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
    )


def test_workers_2_gives_the_in_process_dataset(reference, tmp_path):
    spec, expected = reference
    out = tmp_path / "out"
    manifest = run_sweep(spec, out, workers=2, chunk_size=CHUNK, backend="numpy")
    assert manifest["status"] == "complete"
    assert manifest["timing"]["runs"][0]["mode"] == "LocalCluster 2 workers"
    assert_same_dataset(out, expected)


# evaluated by `eval` in the worker: a function of this module would import it, and with it
# the whole package, into the worker
WORKER_STATE = (
    "__import__('numba').config.NUMBA_NUM_THREADS, "
    "sorted(m for m in ('mrc_core.kernel', 'polars') if m in __import__('sys').modules)"
)


def test_local_cluster_workers_fork_from_the_preloaded_server():
    from pipelines.sweep import _dask_client
    from pipelines.workers import start_worker_server, worker_env

    threads = int(worker_env(2)["NUMBA_NUM_THREADS"])
    with _dask_client(workers=2) as client:
        states = list(client.run(eval, WORKER_STATE).values())
    assert states == [(threads, ["mrc_core.kernel"])] * 2
    # a server started for one thread count is not reused for another: those workers spawn
    other = "forkserver" if worker_env(1) == worker_env(2) else "spawn"
    assert start_worker_server(2) == "forkserver"
    assert start_worker_server(1) == other


def test_a_forkserver_started_by_someone_else_is_not_used():
    """A running server has neither the preload nor the thread counts: the workers spawn."""
    probe = (
        "from multiprocessing import forkserver\n"
        "forkserver.ensure_running()\n"
        "from pipelines.workers import start_worker_server\n"
        "print(start_worker_server(2))\n"
    )
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=REPO)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["spawn"]


def test_killed_worker_loses_and_duplicates_nothing(reference, tmp_path):
    from distributed import Client

    spec, expected = reference
    out = tmp_path / "out"
    with _local_cluster() as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        result = {}

        def sweep():
            try:
                result["manifest"] = run_sweep(
                    spec,
                    out,
                    scheduler=cluster.scheduler_address,
                    chunk_size=CHUNK,
                    backend="numpy",
                )
            except Exception as error:  # noqa: BLE001 - reported by the assertion below
                result["error"] = error

        thread = threading.Thread(target=sweep)
        thread.start()
        deadline = time.time() + 120
        while _committed(out) < 6 and time.time() < deadline and thread.is_alive():
            time.sleep(0.02)
        victim = sorted(pids.values())[0]
        os.kill(victim, signal.SIGKILL)
        killed_at = _committed(out)
        thread.join(timeout=240)
    assert "error" not in result, result.get("error")
    assert killed_at < N_CHUNKS, "the worker was not killed part-way"
    manifest = result["manifest"]
    assert manifest["status"] == "complete"
    assert manifest["rows"]["points_written"] == 240
    assert_same_dataset(out, expected)
