"""The `ray` executor: a study's calls as tasks of a Ray cluster (`pip install -e '.[cluster]'`).

    RayExecutor("")            # a local cluster started on demand, torn down when done
    RayExecutor("auto")        # the cluster `ray start` runs on this machine (RAY_ADDRESS too)
    RayExecutor("10.0.0.5:6379")

Results stream back as tasks finish (`ray.wait`), with at most two tasks per CPU in flight, so
the driver (the only writer of results) sees each one at once and a Ctrl-C loses little. A
task whose worker or node dies (a lost worker: WorkerCrashedError, NodeDiedError, ...) is
submitted again, up to `max_task_retries` times, and counted in `notes()`; an exception raised
by the call itself is not retried, it ends the iteration as it would locally.

Every worker reports the code fingerprint of its control/ and sim/, its SO-101 model and its
MuJoCo version (`store.code_fingerprint`):
a cluster node running other code than the driver would stamp rows with numbers this code did
not compute, so the first mismatch stops the study with a message saying so.

On leaving (normally, on Ctrl-C or on an error) the executor disconnects, which ends its job:
the cluster stops the workers still running its tasks and stays up. A cluster it started
itself (`ray_cluster.LocalCluster`) is then torn down, and its watchdog tears it down too if
the driver is killed outright.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import ray
from ray import exceptions as rex

from .executor_api import Setup
from .ray_cluster import (
    LOOPBACK_ENV,
    PRIVATE_HEAD_ENV,
    STARTED_HERE,
    LocalCluster,
    start_local_cluster,
)
from .store import code_fingerprint

# A lost worker or node: the task's work is lost but the call itself did not fail.
LOST = (
    rex.WorkerCrashedError,
    rex.NodeDiedError,
    rex.LocalRayletDiedError,
    rex.ObjectLostError,
    rex.OwnerDiedError,
)
WAIT_S = 0.25  # ray.wait in slices, so Ctrl-C reaches the driver's Python promptly

_DONE_SETUPS: set[str] = set()
_FINGERPRINT: list[str] = []


def _worker_call(setup: Setup | None, fn: Callable[..., Any], args: tuple) -> tuple:
    """What a Ray task runs: the worker's setup once per process, then the call."""
    if setup is not None:
        tag = f"{setup[0].__module__}.{setup[0].__qualname__}{setup[1]!r}"
        if tag not in _DONE_SETUPS:
            setup[0](*setup[1])
            _DONE_SETUPS.add(tag)
    if not _FINGERPRINT:
        _FINGERPRINT.append(code_fingerprint())
    return os.getpid(), _FINGERPRINT[0], fn(*args)


def _driver_mode(address: str) -> Callable[[], None]:
    """Set up this process as the driver of the cluster at `address`; returns what undoes it.

    For a cluster on this machine's loopback (the one `ray_cluster` starts), have Ray take
    127.0.0.1 as this node's address as the head does (LOOPBACK_ENV); Ray reads that switch
    at import, so it is set on its constants module here. For a head this process started,
    the driver leaves out what the head left out (PRIVATE_HEAD_ENV): its core worker reads those
    settings from the environment when ray.init starts it."""
    host = address.rsplit(":", 1)[0]
    constants = sys.modules.get("ray._private.ray_constants")
    env: dict[str, str] = {}
    loopback = host in ("127.0.0.1", "localhost") and hasattr(constants, "ENABLE_RAY_CLUSTER")
    if loopback:
        env.update(LOOPBACK_ENV)
    if address in STARTED_HERE:
        env.update(PRIVATE_HEAD_ENV)
    if not env:
        return lambda: None
    before = {k: os.environ.get(k) for k in env}
    if loopback:
        flag = constants.ENABLE_RAY_CLUSTER
        constants.ENABLE_RAY_CLUSTER = False
    os.environ.update(env)

    def restore() -> None:
        if loopback:
            constants.ENABLE_RAY_CLUSTER = flag
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value

    return restore


class RayExecutor:
    name = "ray"
    # Twice the local pool's: each task is a round trip through the driver, which hands a
    # worker its next task only once the last one's result is in (about 10 ms between tasks
    # on a busy 2-core machine, against 3 ms for the pool, whose workers take the next call
    # from a queue that already holds it). A Ctrl-C here does not wait for the chunks: the
    # cluster stops the workers.
    max_chunk = 16

    def __init__(
        self,
        address: str = "",
        workers: int = 0,
        *,
        setup: Setup | None = None,
        max_task_retries: int = 3,
        state_dir: str | None = None,
    ):
        self.address = address
        self.requested = workers
        self.workers = workers
        self.setup = setup
        self.max_task_retries = max_task_retries
        self.state_dir = state_dir
        self.cluster: LocalCluster | None = None
        self.retried = 0
        self.worker_pids: set[int] = set()
        self._inflight: list[Any] = []
        self._remote = None
        self._restore: Callable[[], None] = lambda: None

    # -- connect / leave --------------------------------------------------------------------------
    def __enter__(self) -> RayExecutor:
        address = self.address
        if not address:
            self.cluster = start_local_cluster(
                self.requested or (os.cpu_count() or 1), state_dir=self.state_dir
            )
            address = self.cluster.address
        self._restore = _driver_mode(address)
        try:
            ray.init(
                address=address,
                logging_level="warning",
                log_to_driver=False,
                configure_logging=True,
            )
            cpus = int(ray.cluster_resources().get("CPU", 0))
        except BaseException:
            self._leave()
            raise
        if cpus < 1:
            self._leave()
            raise ValueError(f"ray_address={self.address!r}: the cluster offers no CPU")
        self.workers = min(self.requested, cpus) if self.requested > 0 else cpus
        # max_retries=0: a lost worker's task is resubmitted here, counted and capped
        self._remote = ray.remote(num_cpus=1, max_retries=0)(_worker_call).options(
            name="dsgrasp_tasks"
        )
        return self

    def __exit__(self, *exc: object) -> None:
        self._leave()

    def _leave(self) -> None:
        # Our tasks still in flight end with this driver's job: disconnecting finishes the job
        # and the cluster stops the workers it leased to it, whatever they run. (ray.cancel of
        # each task first raced tasks finishing at the same moment, and Ray's own check of its
        # task table then aborted the driver.)
        self._inflight = []
        if ray.is_initialized():
            ray.shutdown()
        if self.cluster is not None:
            self.cluster.stop()
            self.cluster = None
        self._restore()

    # -- the work ---------------------------------------------------------------------------------
    def imap_unordered(
        self, fn: Callable[..., Any], calls: Sequence[tuple]
    ) -> Iterator[tuple[int, Any]]:
        driver_code = code_fingerprint()
        setup = ray.put(self.setup)
        fn_ref = ray.put(fn)
        todo = list(range(len(calls)))[::-1]  # popped from the end: submission in list order
        attempts = dict.fromkeys(range(len(calls)), 0)
        index_of: dict[Any, int] = {}
        limit = 2 * self.workers

        def submit(i: int) -> None:
            ref = self._remote.remote(setup, fn_ref, calls[i])
            index_of[ref] = i
            self._inflight.append(ref)

        while todo or self._inflight:
            while todo and len(self._inflight) < limit:
                submit(todo.pop())
            ready, rest = ray.wait(self._inflight, num_returns=1, timeout=WAIT_S)
            self._inflight = rest
            for ref in ready:
                i = index_of.pop(ref)
                try:
                    pid, code, result = ray.get(ref)
                except LOST as err:
                    attempts[i] += 1
                    if attempts[i] > self.max_task_retries:
                        raise RuntimeError(
                            f"task {i} lost its worker {attempts[i]} times; last: "
                            f"{type(err).__name__}"
                        ) from err
                    self.retried += 1
                    todo.append(i)
                    continue
                except rex.RayTaskError as err:
                    raise err.as_instanceof_cause() from None
                if code != driver_code:
                    raise RuntimeError(
                        f"a Ray worker (pid {pid}) runs other control/sim code, model or MuJoCo "
                        f"(fingerprint {code}) than this driver ({driver_code}): install this same "
                        "lerobot_dsgrasp on every node of the cluster"
                    )
                self.worker_pids.add(pid)
                yield i, result

    def notes(self) -> list[str]:
        if not self.retried:
            return []
        return [f"ray: {self.retried} task(s) lost their worker and ran again"]
