"""An interrupted ``hpam table build`` or ``hpam map build`` (Ctrl-C, kill -9) leaves no process
and no file behind, and Ctrl-C prints one line."""

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads process groups from /proc")

# a grid far too large to finish in the test (~1 min on 2 workers): it is always interrupted
BUILD = ["-m", "hpam_core", "table", "build", "--workers", "2", "--no-progress",
         "--n-p", "200", "--n-eps", "64", "--out", "t.npz"]


def live_members(pgid: int) -> list[int]:
    """Pids of the processes of group ``pgid`` that still run (zombies excluded: they wait for
    init to reap them and hold nothing)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()  # state ppid pgrp ...
        if int(fields[2]) == pgid and fields[0] != "Z":
            pids.append(int(d.name))
    return pids


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def cpu_ticks(pid: int) -> int:
    """User + system CPU time of ``pid`` in clock ticks (0 once it is gone)."""
    try:
        stat = (Path("/proc") / str(pid) / "stat").read_text()
    except OSError:
        return 0
    fields = stat[stat.rindex(")") + 2:].split()  # fields[11], [12]: utime, stime
    return int(fields[11]) + int(fields[12])


def workers_solving(pgid: int, parent: int, n: int = 2) -> bool:
    """At least ``n`` processes of the group besides ``parent`` have run 0.1 s of CPU: past
    their start-up (fork, imports) and into the solves (a readiness signal read from /proc, not
    a guess of how long the start takes on a loaded machine)."""
    tick = os.sysconf("SC_CLK_TCK")
    busy = [pid for pid in live_members(pgid) if pid != parent and cpu_ticks(pid) >= 0.1 * tick]
    return len(busy) >= n


def wait_for(p: subprocess.Popen, ready, what: str, timeout_s: float = 120.0) -> None:
    """Poll ``ready()`` until it holds; fail (killing the group) if ``p`` exits or time runs out."""
    deadline = time.monotonic() + timeout_s
    while not ready():
        if p.poll() is not None or time.monotonic() > deadline:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            raise AssertionError(f"{what}: {p.communicate()}")
        time.sleep(0.05)


def start_build(cwd: Path, argv: list[str] = BUILD, env: dict | None = None,
                ready=None) -> subprocess.Popen:
    """Start the build in its own process group (as a shell does) and return once it is ready:
    ``ready(p)`` holds (default: two of its workers are into their solves)."""
    # SIGINT back to its default in the child: a test run started in the background by a
    # non-interactive shell inherits SIGINT ignored, and Python then installs no Ctrl-C handler
    p = subprocess.Popen([sys.executable, *argv], cwd=cwd, start_new_session=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=_default_sigint)  # noqa: PLW1509 (one signal call)
    if ready is None:
        wait_for(p, lambda: workers_solving(p.pid, p.pid), "build did not start its workers")
    else:
        wait_for(p, lambda: ready(p), "build did not become ready")
    return p


def wait_until_gone(pgid: int, timeout_s: float = 5.0) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while (left := live_members(pgid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


def test_ctrl_c_stops_the_build_with_one_line_and_leaves_nothing(tmp_path):
    p = start_build(tmp_path)
    os.killpg(p.pid, signal.SIGINT)  # what Ctrl-C in a terminal sends: the whole group
    _, err = p.communicate(timeout=30)
    assert p.returncode == 130
    assert err.strip() == "hpam table build: interrupted"
    assert wait_until_gone(p.pid) == []
    assert list(tmp_path.iterdir()) == []


def test_kill_9_of_the_build_takes_its_workers_with_it(tmp_path):
    p = start_build(tmp_path)
    os.kill(p.pid, signal.SIGKILL)  # the parent only: it cannot clean up
    p.communicate(timeout=30)
    left = wait_until_gone(p.pid)
    for pid in left:  # never leave them running, even when the test fails
        os.kill(pid, signal.SIGKILL)
    assert left == []
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_of_a_dask_map_build_is_one_line(tmp_path):
    """The default engine of ``hpam map build`` is a Dask LocalCluster: its nannies and workers
    share the terminal's process group, so without care each prints a KeyboardInterrupt
    traceback (about 60 lines) before the parent's one line."""
    pytest.importorskip("distributed")
    argv = ["-m", "hpam_core", "map", "build", "--engine", "dask", "--workers", "2",
            "--no-progress", "--h-over-r", "1:5:20", "--alpha-deg", "0:150:20", "--out",
            "m.parquet"]  # 400 designs: far too many to finish in the test
    env = {**os.environ, "HPAM_CACHE_DIR": str(tmp_path / "cache")}
    work = tmp_path / "work"
    work.mkdir()
    maps = tmp_path / "cache" / "maps"
    # ready: the cluster up and its first batch solved (each finished batch is written to the
    # cache at once), so the Ctrl-C lands while the workers are solving the next ones
    p = start_build(work, argv, env, ready=lambda p: any(maps.glob("*/*.json")))
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err[-2000:]
    assert err.strip() == "hpam map build: interrupted"
    assert wait_until_gone(p.pid, 10.0) == []
    assert list(work.iterdir()) == []


def cmdline(pid: int) -> str:
    try:
        return (Path("/proc") / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def test_ctrl_c_while_the_dask_cluster_starts_is_one_line(tmp_path):
    """The LocalCluster's 2-5 s start ignored Ctrl-C in this process (so that the workers it
    spawned inherited SIGINT ignored): a Ctrl-C then was lost and the build went on. Ready: two
    processes of the group besides the parent and multiprocessing's resource tracker (the
    workers, or the fork server and a first worker) and no design solved yet; the Ctrl-C must
    end the build at once with the one line, nothing solved, nothing left."""
    pytest.importorskip("distributed")
    argv = ["-m", "hpam_core", "map", "build", "--engine", "dask", "--workers", "2",
            "--no-progress", "--h-over-r", "1:5:20", "--alpha-deg", "0:150:20", "--out",
            "m.parquet"]
    env = {**os.environ, "HPAM_CACHE_DIR": str(tmp_path / "cache")}
    work = tmp_path / "work"
    work.mkdir()
    maps = tmp_path / "cache" / "maps"

    def starting(p) -> bool:
        others = [m for m in live_members(p.pid)
                  if m != p.pid and "resource_tracker" not in cmdline(m)]
        return len(others) >= 2 and not any(maps.glob("*/*.json"))

    p = start_build(work, argv, env, ready=starting)
    os.killpg(p.pid, signal.SIGINT)
    try:
        _, err = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:  # the Ctrl-C was lost: the build went on
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        raise AssertionError("Ctrl-C during the cluster's start was lost") from None
    assert p.returncode == 130, err[-2000:]
    assert err.strip() == "hpam map build: interrupted"
    assert not any(maps.glob("*/*.json"))  # it landed during the start: nothing solved
    assert wait_until_gone(p.pid, 10.0) == []
    assert list(work.iterdir()) == []


def test_dask_workers_log_nothing_below_critical():
    """The cause of the lines above, checked without a race: a LocalCluster worker that misses
    its heartbeat while the scheduler shuts down logs it at ERROR, so the workers' ``distributed``
    loggers must be at CRITICAL (on the parent's side too)."""
    pytest.importorskip("distributed")
    import logging

    from hpam_core.infra.executors import open_executor

    with open_executor("dask", workers=1) as ex:
        levels = ex.client.run(lambda: logging.getLogger("distributed").getEffectiveLevel())
        pids = list(ex.client.run(os.getpid).values())
        # the workers ignore Ctrl-C (SigIgn bit of SIGINT), this process does not
        ignored = [int(next(line for line in Path(f"/proc/{pid}/status").read_text().splitlines()
                            if line.startswith("SigIgn:")).split()[1], 16) >> (signal.SIGINT - 1) & 1
                   for pid in pids]
        assert signal.getsignal(signal.SIGINT) is not signal.SIG_IGN
    assert list(levels.values()) and min(levels.values()) >= logging.CRITICAL
    assert ignored == [1]


def test_terminate_stops_the_pool_by_the_pids_its_workers_report():
    """The cleanup reached into ProcessPoolExecutor's private ``_processes``; now each worker
    reports its pid at start (``worker_pids``) and ``terminate`` stops those (Python 3.14's
    ``terminate_workers`` where it exists)."""
    import inspect

    from hpam_core.infra import pool

    assert "_processes" not in inspect.getsource(pool)
    ex = pool.process_pool(2)
    futs = [ex.submit(time.sleep, 60) for _ in range(2)]
    deadline = time.monotonic() + 60
    while len(pool.worker_pids(ex)) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    pids = pool.worker_pids(ex)
    assert len(pids) == 2 and all(Path(f"/proc/{p}").exists() for p in pids)
    t0 = time.monotonic()
    pool.terminate(ex)
    assert time.monotonic() - t0 < 5.0
    gone = [p for p in pids if not Path(f"/proc/{p}").exists()
            or (Path(f"/proc/{p}/stat").read_text().split(")")[-1].split()[0] == "Z")]
    assert gone == pids
    assert all(f.cancelled() or f.done() for f in futs)
