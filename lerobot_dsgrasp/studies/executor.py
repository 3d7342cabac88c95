"""Where a study's work runs: `local` (a process pool on this machine, or this process) or `ray`
(the tasks of a Ray cluster, `studies.ray_executor`, imported only when chosen).

Both take the same work, a list of calls `fn(*args)` of picklable module-level functions, and
hand back each call's result the moment it finishes, tagged with its position in the list, so
the driver alone writes results (the sweep's JSONL) in whatever order they arrive:

    with make_executor("local", workers=2) as ex:
        for i, result in ex.imap_unordered(fn, [(a, b), (c, d)]):
            ...

A study's results never depend on the executor: the calls are deterministic and the
executor only moves them. A call that raises ends the iteration with that exception (the
sweep's trial chunks catch a trial's own error and return it as a result, so one broken
trial never ends a sweep).

The sweep's unit of work is a chunk of trials (`run_chunk`): a few trials per call keep the
pool's hand-offs (pickling, pipes, the driver waking up) out of the workers' way.
"""

from __future__ import annotations

import concurrent.futures as cf
import importlib.util
import multiprocessing as mp
import os
import select
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from .executor_api import Executor, Setup

EXECUTORS = ("local", "ray")


def make_executor(
    name: str,
    workers: int = 0,
    *,
    ray_address: str = "",
    setup: Setup | None = None,
    preload: Sequence[str] = (),
    state_dir: str | None = None,
) -> Executor:
    """The executor called `name` (EXECUTORS). workers: 0 = every core (local) or every CPU of
    the cluster (ray); setup runs once in each worker before its first call; preload lists
    modules the local pool's server imports once for all its workers; state_dir is where a
    Ray cluster started on demand leaves its address and watchdog pid (for tests and users)."""
    if name == "local":
        return LocalExecutor(workers, setup=setup, preload=preload)
    if name == "ray":
        try:
            from .ray_executor import RayExecutor
        except ImportError as err:
            raise ValueError(
                f"executor='ray' needs Ray ({err}); accepted: 'local', or install the cluster "
                "extra: pip install -e '.[cluster]'"
            ) from None
        return RayExecutor(ray_address, workers, setup=setup, state_dir=state_dir)
    raise ValueError(f"executor={name!r} is invalid; accepted: {' | '.join(EXECUTORS)}")


def check_executor(prefix: str, name: object, ray_address: object) -> None:
    """Check an executor choice (fields `<prefix>executor`, `<prefix>ray_address`); raises
    ValueError naming the field, the value and what is accepted."""
    if name not in EXECUTORS:
        raise ValueError(f"{prefix}executor={name!r} is invalid; accepted: {' | '.join(EXECUTORS)}")
    if not isinstance(ray_address, str):
        raise ValueError(
            f"{prefix}ray_address={ray_address!r} is invalid; accepted: '' (a local cluster "
            "started on demand), 'auto', or host:port of a running cluster"
        )
    if name == "ray" and importlib.util.find_spec("ray") is None:
        raise ValueError(
            f"{prefix}executor='ray' needs Ray, which is not installed; accepted: 'local', or "
            "install the cluster extra: pip install -e '.[cluster]'"
        )


def _init_worker(driver_pid: int, setup: Setup | None) -> None:
    # Ctrl-C goes to the whole process group; only the driver handles it, so a worker never
    # dies half-way through a call and the driver decides what is kept.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    end_with(driver_pid)
    if setup is not None:
        setup[0](*setup[1])


def end_with(pid: int) -> None:
    """End this process the moment process `pid` (the driver) has ended, however it ended.

    A pool worker waits on the call queue, whose write end every worker holds as well, so a
    SIGKILLed driver never gives it end-of-file: without this the workers live on, holding the
    forkserver's alive pipe and the resource tracker's (both then stay too, about 0.9 GB). A
    daemon thread waits on a pidfd of the driver (or polls where there is none) and exits.
    """
    try:
        fd = os.pidfd_open(pid)
    except ProcessLookupError:
        os._exit(1)
    except (AttributeError, OSError):  # no pidfd (not Linux >= 5.3): poll
        fd = None

    def watch() -> None:
        if fd is not None:
            select.select([fd], [], [])
        else:
            while _alive(pid):
                time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="dsgrasp-driver-watch", daemon=True).start()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class LocalExecutor:
    """A process pool on this machine (forkserver), or this process when workers == 1."""

    name = "local"
    # a Ctrl-C waits for at most this many trials per worker
    max_chunk = 8

    def __init__(self, workers: int = 0, *, setup: Setup | None = None, preload=()):
        self.requested = workers
        self.workers = workers if workers > 0 else (os.cpu_count() or 1)
        self.setup = setup
        self.preload = list(preload)
        self._pool: cf.ProcessPoolExecutor | None = None

    def __enter__(self) -> LocalExecutor:
        if self.workers > 1:
            # forkserver, not fork: a caller may already run threads (torch/OpenMP pools, a
            # notebook's kernel), and forking a threaded process can deadlock the child. The
            # server imports the preloaded modules once and forks every worker from itself.
            ctx = mp.get_context("forkserver")
            if self.preload:
                ctx.set_forkserver_preload(self.preload)
            self._pool = cf.ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=ctx,
                initializer=_init_worker,
                initargs=(os.getpid(), self.setup),
            )
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def imap_unordered(
        self, fn: Callable[..., Any], calls: Sequence[tuple]
    ) -> Iterator[tuple[int, Any]]:
        if self._pool is None:  # in this process; what setup prepares is made on first use
            for i, args in enumerate(calls):
                yield i, fn(*args)
            return
        futures = {self._pool.submit(fn, *args): i for i, args in enumerate(calls)}
        try:
            for fut in cf.as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            for fut in futures:
                fut.cancel()

    def notes(self) -> list[str]:
        return []


# -- the sweep's unit of work -------------------------------------------------------------------
@dataclass(frozen=True)
class Done:
    """One finished trial as the worker hands it back (error set: the trial raised)."""

    index: int
    key: str
    row: dict | None
    trace: dict | None
    seconds: float
    error: str | None = None


def run_chunk(trial_fn: Callable, items: Sequence[tuple[int, str, Any]]) -> list[Done]:
    """Run each (grid index, key, TrialConfig) with `trial_fn`, timing each trial alone."""
    out = []
    for index, key, tc in items:
        t0 = time.perf_counter()
        try:
            result = trial_fn(tc)
        except Exception as err:  # noqa: BLE001 - one broken trial must not end a sweep
            out.append(Done(index, key, None, None, 0.0, f"{type(err).__name__}: {err}"))
            continue
        dt = time.perf_counter() - t0
        out.append(Done(index, key, result.as_row(), result.trace, dt))
    return out


def chunk_size(n_items: int, workers: int, requested: int = 0, cap: int = 8) -> int:
    """Trials per call: `requested` if > 0, else enough calls for every worker to take about
    8 (so the last ones even out), at most `cap` trials each (the executor's max_chunk; on the
    local pool a Ctrl-C waits for at most one chunk per worker); one in this process
    (workers = 1), where a chunk saves nothing."""
    if requested > 0:
        return requested
    if workers <= 1:
        return 1
    return max(1, min(cap, n_items // (8 * max(1, workers))))


def chunked(items: Sequence, size: int) -> list[list]:
    return [list(items[i : i + size]) for i in range(0, len(items), size)]
