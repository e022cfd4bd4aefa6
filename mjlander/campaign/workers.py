"""Local worker processes for campaigns: spawned, one run each at a time, watched, replaced.

The parent hands each worker one run index over a pipe and reads back ``("started", k)`` and then
``("done", result)``. So it always knows which run a worker holds:

* a worker that dies (segfault, OOM kill, ``os._exit``) is replaced; the run it had started is
  retried once in a fresh worker, and a run that kills its worker twice is an ``error`` result;
  a worker that dies before it starts its run (killed during start-up) costs nothing, its run is
  handed on;
* a run that holds its worker past the wall-clock limit (counted from ``started``, after the
  worker's one-off ``prepare``, e.g. loading the compiled callback) has the worker
  killed and replaced: an ``error`` result with reason ``wall-clock limit``, the campaign goes on;
* a worker never outlives the parent: it exits when the parent's pipe closes, and a watch thread
  ends it within `WATCH_S` of the parent's death, even mid-run or mid-start-up (the parent's pid is
  handed over, not read in the child, so a parent that died first is seen too).

Workers ignore SIGINT: the user's Ctrl-C reaches the parent, which stops them.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
from collections import deque
from multiprocessing.connection import wait
from typing import Any, Callable, Iterator

Result = tuple[int, dict, dict]  # (run index, report, runs.csv row)
Failed = Callable[[int, str], Result]  # an error result for run k, with a reason

WATCH_S = 0.2  # [s] how often a worker looks for its parent
KILL_GRACE_S = 5.0  # [s] past the limit before a worker is killed (the run may end itself first)
STARTUP_DEATHS = 3  # per worker slot: this many deaths before any run started is a broken setup


class WorkersFailed(RuntimeError):
    """Worker processes die before they start any run (a broken environment; see stderr)."""


def _watch_parent(parent_pid: int) -> None:
    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(WATCH_S)
        os._exit(1)  # the parent is gone (SIGKILL, OOM): nobody will read our results

    threading.Thread(target=watch, name="mjlander-parent-watch", daemon=True).start()


def _serve(conn, parent_pid: int, fn: Callable[[Any, int], Result], arg: Any,
           failed: Failed, prepare: Callable[[], None] | None) -> None:
    """A worker's life: ``prepare()`` once, then runs from the pipe until it closes or says
    None (a ``prepare`` that raises is left to the runs: each then fails with its reason)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _watch_parent(parent_pid)
    if prepare is not None:
        try:
            prepare()
        except Exception:
            pass
    while True:
        try:
            k = conn.recv()
        except (EOFError, OSError):
            return
        if k is None:
            return
        conn.send(("started", k))
        try:
            result = fn(arg, k)
        except BaseException as exc:  # SystemExit, KeyboardInterrupt: this run's error only
            result = failed(k, f"{type(exc).__name__}: {exc}")
        try:
            conn.send(("done", result))
        except Exception as exc:  # a result that does not pickle (nothing was sent)
            conn.send(("done", failed(k, f"{type(exc).__name__}: {exc}")))


class _Worker:
    def __init__(self, ctx, fn, arg, failed: Failed, prepare: Callable[[], None] | None):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, os.getpid(), fn, arg, failed, prepare),
                                daemon=True, name="mjlander-worker")
        self.proc.start()
        child.close()
        self.run: int | None = None  # the run handed over
        self.started_at: float | None = None  # when it said it started that run

    def give(self, k: int) -> None:
        self.run, self.started_at = k, None
        try:
            self.conn.send(k)
        except OSError:  # it died since: seen on the next pass, and the run handed on
            pass

    def stop(self, now: bool) -> None:
        if not now and self.proc.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.proc.join(5.0)
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self.conn.close()


def results(fn: Callable[[Any, int], Result], arg: Any, todo: list[int], workers: int,
            failed: Failed, wall_limit_s: float | None = None,
            prepare: Callable[[], None] | None = None) -> Iterator[Result]:
    """``fn(arg, k)`` for every k in ``todo``, in up to ``workers`` spawned processes, as the
    results come (see the module docstring for deaths and the wall-clock limit); each worker
    calls ``prepare()`` once before its first run. ``fn``, ``arg``, ``failed`` and ``prepare``
    must pickle."""
    ctx = mp.get_context("spawn")
    queue = deque(todo)
    pool: list[_Worker] = []
    deaths: dict[int, int] = {}
    startup_deaths = 0
    try:
        while queue or any(w.run is not None for w in pool):
            for w in pool:
                if w.run is None and queue:
                    w.give(queue.popleft())
            while queue and len(pool) < workers:
                pool.append(_Worker(ctx, fn, arg, failed, prepare))
                pool[-1].give(queue.popleft())
            for w, event in _events(pool, wall_limit_s):
                k = w.run
                if event == "started":
                    w.started_at = time.monotonic()
                elif isinstance(event, tuple):  # ("done", result)
                    w.run = None
                    yield event[1]
                else:  # "died" or "limit": the worker goes, a fresh one takes its place
                    pool.remove(w)
                    w.stop(now=True)
                    if k is None:
                        continue
                    if event == "limit":
                        yield failed(k, f"wall-clock limit: {wall_limit_s:g} s (its worker "
                                        "stopped and replaced)")
                    elif w.started_at is None:  # died before it began the run: hand it on
                        startup_deaths += 1
                        if startup_deaths > STARTUP_DEATHS * workers:
                            raise WorkersFailed("worker processes die before they start a run "
                                                "(see stderr)")
                        queue.appendleft(k)
                    elif deaths.setdefault(k, 0) == 0:
                        deaths[k] = 1
                        queue.appendleft(k)  # once more, in a fresh worker
                    else:
                        yield failed(k, "worker process died while running this run (twice)")
    finally:
        busy = any(w.run is not None for w in pool)  # interrupted: stop them now
        for w in pool:
            w.stop(now=busy)


def _events(pool: list[_Worker], wall_limit_s: float | None) -> list:
    """What happened next, one event per worker at most: (worker, "started" | ("done", result)
    | "died" | "limit")."""
    ready = set(wait([w.conn for w in pool] + [w.proc.sentinel for w in pool], timeout=1.0))
    out = []
    for w in pool:
        if w.conn in ready:
            try:
                msg = w.conn.recv()
            except (EOFError, OSError):  # its end of the pipe closed: it is gone
                out.append((w, "died"))
                continue
            out.append((w, "started" if msg[0] == "started" else msg))
        elif w.proc.sentinel in ready:
            out.append((w, "died"))
        elif (wall_limit_s is not None and w.started_at is not None and w.run is not None
              and time.monotonic() - w.started_at > wall_limit_s + KILL_GRACE_S):
            out.append((w, "limit"))
    return out
