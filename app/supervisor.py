"""The worker supervisor of ``disasm serve``: notice a dead worker, reap it, restart it.

A thread of the server process polls its worker subprocess. When the worker's main process
exits (``kill -9``, OOM killer, a crash), the supervisor

* logs it at ERROR with the exit code or the signal,
* kills whatever is left of the worker's process group (pool processes) and reaps the main
  process — no zombie, no orphan,
* records the death so ``/readyz`` answers 503 ("no planning worker alive ...") until a
  new worker runs, and
* starts a new worker after a back-off: ``worker_restart_initial_s`` doubling per death up
  to ``worker_restart_max_s``, back to the initial delay once a worker ran
  ``worker_restart_reset_s`` before dying.

The jobs the dead worker was running are re-sent by the reconciler of the server process
once their heartbeat is stale; messages queued meanwhile wait in the broker for the new worker.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Backoff:
    """Restart delays: ``initial_s`` doubling per consecutive death, at most ``max_s``."""

    initial_s: float = 1.0
    max_s: float = 30.0
    reset_after_s: float = 60.0
    factor: float = 2.0

    def delay(self, consecutive_deaths: int) -> float:
        """Delay before restart number ``consecutive_deaths`` (1: the first death after a stable run)."""
        n = max(1, consecutive_deaths)
        return float(min(self.max_s, self.initial_s * self.factor ** (n - 1)))

    def next_count(self, consecutive_deaths: int, uptime_s: float) -> int:
        """The consecutive-death count after a worker died having run ``uptime_s``."""
        return 1 if uptime_s >= self.reset_after_s else consecutive_deaths + 1


def describe_exit(returncode: int) -> str:
    """``killed by signal 9 (SIGKILL)`` / ``exited with code 1`` (Popen's negative codes are signals)."""
    if returncode < 0:
        try:
            name = signal.Signals(-returncode).name
        except ValueError:
            name = "unknown"
        return f"killed by signal {-returncode} ({name})"
    return f"exited with code {returncode}"


@dataclass(frozen=True)
class WorkerStatus:
    """A snapshot for ``/readyz``: ``alive`` is false between a death and the restart."""

    alive: bool
    pid: int | None
    restarts: int
    started_at: float | None  # time.time() of the current worker's start
    died_at: float | None  # time.time() of the last death
    last_exit: str | None
    restart_at: float | None  # time.time() the next start is due (while not alive)

    def failure(self, now: float, last_beat_age_s: float | None) -> str | None:
        """The ``/readyz`` failure text, or ``None`` when the worker process is running."""
        if self.alive:
            return None
        parts = []
        if self.last_exit is not None and self.died_at is not None:
            parts.append(f"worker pid {self.pid} {self.last_exit} {now - self.died_at:.1f} s ago")
        if self.restart_at is not None:
            parts.append(f"restart in {max(0.0, self.restart_at - now):.1f} s")
        beat = "never" if last_beat_age_s is None else f"{last_beat_age_s:.1f} s ago"
        parts.append(f"last heartbeat {beat}")
        return f"worker: no planning worker alive ({'; '.join(parts)})"


Spawn = Callable[[], "subprocess.Popen[bytes]"]


class WorkerSupervisor:
    """Keeps one worker subprocess running (see the module docstring)."""

    def __init__(
        self,
        spawn: Spawn,
        backoff: Backoff,
        pidfile: Path | None = None,
        poll_s: float = 0.2,
        stop_timeout_s: float = 60.0,
        on_death: Callable[[int], None] | None = None,
    ) -> None:
        self.spawn = spawn
        self.backoff = backoff
        self.pidfile = pidfile
        self.poll_s = poll_s
        self.stop_timeout_s = stop_timeout_s
        self.on_death = on_death
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._proc: subprocess.Popen[bytes] | None = None
        self._started_mono = 0.0
        self._status = WorkerStatus(False, None, 0, None, None, None, None)
        self._consecutive = 0
        self._thread = threading.Thread(target=self._loop, name="disasm-worker-supervisor", daemon=True)

    # ---------------------------------------------------------------- public
    def start(self) -> None:
        self._start_worker()
        self._thread.start()

    def status(self) -> WorkerStatus:
        with self._lock:
            return self._status

    @property
    def pid(self) -> int | None:
        return self.status().pid

    def stop(self) -> None:
        """Stop supervising and shut the worker down (warm, SIGKILL to its group as a last resort)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=10)
        with self._lock:
            proc = self._proc
            self._proc = None
        if proc is not None:
            stop_worker_process(proc, self.stop_timeout_s)
        if self.pidfile is not None:
            self.pidfile.unlink(missing_ok=True)

    # ---------------------------------------------------------------- internals
    def _start_worker(self) -> None:
        proc = self.spawn()
        self._started_mono = time.monotonic()
        # the pid file first: whoever sees the status say "alive" finds the new pid there too
        # (written after it, a reader could meet the dead worker's pid: seen once in CI)
        if self.pidfile is not None:
            tmp = self.pidfile.with_suffix(".tmp")
            tmp.write_text(f"{proc.pid}\n")
            tmp.replace(self.pidfile)
        with self._lock:
            self._proc = proc
            old = self._status
            restarts = old.restarts + (1 if old.pid is not None else 0)
            self._status = replace(
                old, alive=True, pid=proc.pid, restarts=restarts, started_at=time.time(), restart_at=None
            )
        log.info("planning worker started (pid %d)", proc.pid)

    def _loop(self) -> None:
        while not self._stop.wait(self.poll_s):
            with self._lock:
                proc = self._proc
            if proc is None or not _has_exited(proc.pid):
                continue
            if self._stop.is_set():  # shutting down: stop() reaps it
                return
            self._handle_death(proc)
            due = self.status().restart_at or 0.0
            if self._stop.wait(max(0.0, due - time.time())):
                return
            try:
                self._start_worker()
            except Exception:
                log.exception("could not restart the planning worker; retrying")
                with self._lock:
                    self._proc = None
                self._retry_start()

    def _retry_start(self) -> None:
        while not self._stop.is_set():
            self._consecutive += 1
            delay = self.backoff.delay(self._consecutive)
            with self._lock:
                self._status = replace(self._status, alive=False, restart_at=time.time() + delay)
            if self._stop.wait(delay):
                return
            try:
                self._start_worker()
                return
            except Exception:
                log.exception("could not restart the planning worker; retrying")

    def _handle_death(self, proc: subprocess.Popen[bytes]) -> None:
        # The main process is a zombie now: its pid (and so its process group id) cannot be
        # reused until it is reaped, so killing the group first cannot hit a stranger.
        _kill_group(proc.pid)
        returncode = proc.wait()
        uptime = time.monotonic() - self._started_mono
        self._consecutive = self.backoff.next_count(self._consecutive, uptime)
        delay = self.backoff.delay(self._consecutive)
        exit_text = describe_exit(returncode)
        now = time.time()
        with self._lock:
            self._status = replace(
                self._status, alive=False, died_at=now, last_exit=exit_text, restart_at=now + delay
            )
        log.error(
            "planning worker pid %d %s after %.1f s; restarting it in %.1f s (death %d in a row)",
            proc.pid,
            exit_text,
            uptime,
            delay,
            self._consecutive,
        )
        if self.on_death is not None:
            try:
                self.on_death(proc.pid)
            except Exception:
                log.warning("worker death hook failed", exc_info=True)


def _has_exited(pid: int) -> bool:
    """True when child ``pid`` has exited — without reaping it (``WNOWAIT``)."""
    try:
        info = os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
    except ChildProcessError:
        return True  # already reaped
    return info is not None


def _kill_group(pgid: int) -> None:
    """SIGKILL what is left of a dead worker's process group (its pool processes)."""
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, signal.SIGKILL)


def stop_worker_process(worker: subprocess.Popen[bytes], timeout_s: float = 60.0) -> None:
    """Warm shutdown: SIGTERM to the worker's main process only (it stops its pool; signalling
    the pool processes directly can deadlock billiard's queues), SIGKILL to the group as a last resort."""
    if worker.returncode is not None:
        return
    if _has_exited(worker.pid):  # died on its own: clear its group while the pid is still held
        _kill_group(worker.pid)
        worker.wait()
        return
    worker.terminate()
    try:
        worker.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        log.warning("worker %d did not stop within %.0f s; killing it", worker.pid, timeout_s)
        _kill_group(worker.pid)
        worker.wait(timeout=10)
