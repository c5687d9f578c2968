"""Run independent jobs on local processes or on Ray; results come back to the driver.

``run_jobs(fn, jobs, on_result, backend=...)`` calls ``fn(job)`` for every job, on:

- ``local``: this machine. One worker runs in this process; more are spawned processes
  (a ``concurrent.futures`` process pool).
- ``ray``: a Ray cluster: a local instance of ``workers`` CPUs started for the run, or the
  cluster at ``address`` (``--ray-address``, else ``RAY_ADDRESS``), every node with the package
  installed. Each job is a Ray task of one CPU.

A job whose worker process dies (killed, out of memory, a lost node) runs again, up to
``max_retries`` times: Ray reruns the task; a local pool of two or more workers that lost one is
replaced by a new pool, which runs every job the old one had not finished (only the job whose
worker died counts a rerun). One local worker runs the jobs in this process, where a crash ends the
command.

Either way ``on_result(index, result)`` runs in the driver as each job finishes, so the driver
is the only writer of the output folder. A job that raises does not stop the others: once every
job has run, :class:`JobsFailedError` lists the failed ones and why. Ctrl-C cancels what is still
running and re-raises; what the driver has written by then is complete.
"""

from __future__ import annotations

import argparse
import collections
import os
import pickle
import signal
import sys
import tempfile
import traceback
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TypeVar

from tqdm import tqdm

#: The backends a command's ``--backend`` takes; ``local`` is the default.
BACKENDS = ("local", "ray")
#: How often a job runs again after its worker process died (Ray, or a local pool of two or more).
DEFAULT_MAX_RETRIES = 3
#: Jobs kept in flight per cluster CPU, so a long sweep does not hold every job in Ray's store.
_IN_FLIGHT_PER_CPU = 2
#: Finished jobs between looks at the cluster's size.
_RESIZE_EVERY = 32
#: How long a stopped run waits for its cancelled jobs on a cluster to end [s].
_CANCEL_WAIT_S = 10.0

J = TypeVar("J")
R = TypeVar("R")


class BackendUnavailableError(OSError):
    """The backend asked for cannot run here: Ray not installed, or its cluster not reachable."""


@dataclass(frozen=True)
class Backend:
    """Where jobs run: ``name`` one of :data:`BACKENDS`.

    ``workers``: processes for ``local``; for ``ray``, the jobs at once on the Ray instance started
    for the run (a cluster joined at ``address`` uses all of its own CPUs). ``max_retries``:
    the reruns of a job whose worker process died (on ``local``, the job running on the worker
    that died, or, where that cannot be told, every job that had started). ``cpus_per_job``: the
    CPUs Ray reserves for each job (a job that starts processes of its own); the local backend
    runs one job a worker.
    """

    name: str = "local"
    workers: int = 1
    address: str | None = None
    max_retries: int = DEFAULT_MAX_RETRIES
    cpus_per_job: int = 1

    def __post_init__(self) -> None:
        if self.name not in BACKENDS:
            raise ValueError(f"unknown backend {self.name!r}; choose from {list(BACKENDS)}")
        if self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers}")
        if self.address is not None and self.name != "ray":
            raise ValueError("a Ray address needs --backend ray")
        if self.max_retries < 0:
            raise ValueError(f"max_retries must be at least 0, got {self.max_retries}")
        if self.cpus_per_job < 1:
            raise ValueError(f"cpus_per_job must be at least 1, got {self.cpus_per_job}")

    def check_available(self) -> None:
        """Raise :class:`BackendUnavailableError` now, before a command writes anything, if it cannot run."""
        if self.name == "ray":
            import_ray()


@dataclass(frozen=True)
class JobFailure:
    """A job that raised: its index and description, the error (``Type: message``), where it was raised."""

    index: int
    job: str
    error: str
    where: str

    def line(self) -> str:
        return f"{self.job}: {self.error} ({self.where})"


class JobsFailedError(RuntimeError):
    """Some jobs raised; the others ran and their results were handed to the driver."""

    #: Failures listed in the message; the rest are counted.
    SHOWN = 10

    def __init__(self, failures: Sequence[JobFailure], total: int) -> None:
        self.failures = tuple(failures)
        self.total = total
        lines = [failure.line() for failure in self.failures[: self.SHOWN]]
        if len(self.failures) > self.SHOWN:
            lines.append(f"... and {len(self.failures) - self.SHOWN} more")
        super().__init__(f"{len(self.failures)} of {total} jobs failed:\n  " + "\n  ".join(lines))


def add_backend_options(parser: argparse.ArgumentParser) -> None:
    """``--backend`` and ``--ray-address`` (read back with :func:`backend_from_args`)."""
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="local",
        help="where the jobs run: local processes (the default) or Ray (the [ray] extra; docs/cluster.md)",
    )
    parser.add_argument(
        "--ray-address",
        metavar="ADDRESS",
        help="with --backend ray: the cluster to join (host:port of `ray start --head`, or auto for the one "
        "started on this machine; default: $RAY_ADDRESS, else a new Ray instance of --workers CPUs here)",
    )


def backend_from_args(args: argparse.Namespace) -> Backend:
    """The :class:`Backend` that ``--backend``, ``--ray-address`` and ``--workers`` (if any) name."""
    return Backend(name=args.backend, workers=getattr(args, "workers", 1), address=args.ray_address)


#: True in a process the runner started for jobs (a pool worker, a Ray worker); False in the driver.
_IN_WORKER = False
#: This worker's setup failure, "Type: message" and where, if its setup raised.
_SETUP_FAILURE: tuple[str, str] | None = None
#: In a local pool's worker: where it announces each job it starts (see _run_pool).
_STARTED: Any = None


def in_worker() -> bool:
    """Whether this process is one the runner started for jobs, not the driver.

    A setup that tunes the process for one job at a time (one torch thread, as its neighbours
    use the other cores) asks this first: one local worker's setup runs in the driver itself.
    """
    return _IN_WORKER


def _worker_setup(setup: Callable[..., None] | None, *setup_args: Any) -> None:
    """A spawned worker's first call: mark the process, run the setup, keep its failure for the jobs."""
    global _IN_WORKER, _SETUP_FAILURE
    _IN_WORKER = True
    if setup is None:
        return
    try:
        setup(*setup_args)
    except Exception as error:
        _SETUP_FAILURE = (f"worker setup: {type(error).__name__}: {error}", _where(error))


def _pool_worker_setup(started: Any, setup_file: str) -> None:
    """A local pool worker's first call: keep the queue it announces its jobs on, then set up.

    ``setup_file`` holds ``(setup, setup_args)``, pickled.
    """
    global _STARTED, _SETUP_FAILURE
    _STARTED = started
    try:
        with open(setup_file, "rb") as stream:
            setup, setup_args = pickle.load(stream)
    except Exception as error:
        _worker_setup(None)
        _SETUP_FAILURE = (f"worker setup: reading it: {type(error).__name__}: {error}", _where(error))
        return
    _worker_setup(setup, *setup_args)


def _where(error: BaseException) -> str:
    frames = traceback.extract_tb(error.__traceback__)
    if not frames:
        return "no traceback"
    last = frames[-1]
    return f"{os.path.basename(last.filename)}:{last.lineno} in {last.name}"


def _call(fn: Callable[[Any], Any], item: tuple[int, Any]) -> tuple[int, bool, Any]:
    """``fn(job)`` as (index, True, result) or, if it raised, (index, False, (error, where))."""
    index, job = item
    if _SETUP_FAILURE is not None:
        return index, False, _SETUP_FAILURE
    if _STARTED is not None:
        _STARTED.put((os.getpid(), index))
    try:
        return index, True, fn(job)
    except (Exception, SystemExit) as error:
        # SystemExit too: a job's sys.exit() fails that job, not the command (a pool worker
        # would hand it to the driver, which would raise it).
        return index, False, (f"{type(error).__name__}: {error}", _where(error))


def _call_pickled(
    fn: Callable[[Any], Any], item: tuple[int, Any], dumps: Callable[..., bytes] = pickle.dumps
) -> tuple[int, bool, Any]:
    """:func:`_call` in a worker process, with the result pickled there by ``dumps``.

    A result that will not pickle, or not unpickle in the driver, then fails its own job with a
    plain message, and breaks no local pool. The cost is a copy of the result's bytes on either side.
    """
    index, ok, value = _call(fn, item)
    if not ok:
        return index, ok, value
    try:
        return index, True, dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as error:
        return index, False, (f"its result would not pickle: {type(error).__name__}: {error}", "worker")


def _unpickled(outcome: tuple[int, bool, Any]) -> tuple[int, bool, Any]:
    """A :func:`_call_pickled` outcome with its result unpickled, or the job's failure to unpickle."""
    index, ok, value = outcome
    if not ok:
        return outcome
    try:
        return index, True, pickle.loads(value)
    except Exception as error:
        return index, False, (f"its result would not unpickle here: {type(error).__name__}: {error}", "driver")


def run_jobs(
    fn: Callable[[J], R],
    jobs: Sequence[J],
    on_result: Callable[[int, R], None],
    *,
    backend: Backend | None = None,
    setup: Callable[..., None] | None = None,
    setup_args: tuple[Any, ...] = (),
    desc: str = "jobs",
    unit: str = "job",
    progress: bool = True,
    done_before: int = 0,
    describe: Callable[[J], str] = repr,
) -> None:
    """Run ``fn(job)`` for each of ``jobs`` on ``backend``; ``on_result(index, result)`` as each ends.

    ``fn`` and ``setup`` are module-level functions (workers import them by name); jobs, results
    and ``setup_args`` are picklable. ``setup(*setup_args)`` runs once in each worker process
    before its first job (in this process for one local worker). ``done_before`` jobs already done
    (a resumed run) start the progress bar. Raises :class:`JobsFailedError` after all jobs ran if any
    raised; ``on_result``'s own errors and Ctrl-C stop the run at once.
    """
    backend = backend or Backend()
    backend.check_available()
    failures: list[JobFailure] = []
    with tqdm(total=done_before + len(jobs), initial=done_before, desc=desc, unit=unit, disable=not progress) as bar:
        runner = _run_ray if backend.name == "ray" else _run_local
        for index, ok, value in runner(fn, jobs, backend, setup, setup_args):
            if ok:
                on_result(index, value)
            else:
                failures.append(JobFailure(index, describe(jobs[index]), *value))
                bar.set_postfix(failed=len(failures))
            bar.update(1)
    if failures:
        raise JobsFailedError(sorted(failures, key=lambda failure: failure.index), len(jobs))


def _run_local(
    fn: Callable[[Any], Any],
    jobs: Sequence[Any],
    backend: Backend,
    setup: Callable[..., None] | None,
    setup_args: tuple[Any, ...],
) -> Iterator[tuple[int, bool, Any]]:
    if not jobs:
        return
    if backend.workers == 1 or len(jobs) == 1:
        if setup is not None:
            setup(*setup_args)
        for item in enumerate(jobs):
            yield _call(fn, item)
        return
    # Worker processes that may start processes of their own (train-assist's env processes),
    # unlike multiprocessing.Pool's daemonic ones. A worker that dies breaks the whole pool: a
    # new pool then runs every job that had not finished. The job whose worker died counts one
    # rerun; the others, stopped with the pool or still queued, run again without counting.
    remaining = list(enumerate(jobs))
    deaths: collections.Counter[int] = collections.Counter()
    while remaining:
        lost = _LostJobs()
        yield from _run_pool(fn, remaining, backend, setup, setup_args, lost)
        # Where the dead worker's job cannot be told, every job that had started counts; where
        # none had, a worker died outside any job (in its setup): all count, so the reruns end.
        unfinished = set(lost.unfinished)
        for index in (lost.killers & unfinished) or (lost.started & unfinished) or unfinished:
            deaths[index] += 1
        remaining = []
        for index in sorted(lost.unfinished):
            if deaths[index] > backend.max_retries:
                times = "time" if deaths[index] == 1 else "times"
                error = f"{lost.unfinished[index]} (its worker died {deaths[index]} {times})"
                yield index, False, (error, _DEAD_WORKER)
            else:
                remaining.append((index, jobs[index]))
        if remaining:
            tqdm.write(
                f"a local worker died: {len(remaining)} unfinished jobs run again on a new pool", file=sys.stderr
            )


#: Where a job was when its worker process died (the failure's ``where``).
_DEAD_WORKER = "local worker process"


@dataclass
class _LostJobs:
    """What a broken pool left.

    ``unfinished``: index -> the pool's error; ``started``: the jobs that had started;
    ``killers``: those running on a worker that died of itself, not stopped by the pool.
    """

    unfinished: dict[int, str] = field(default_factory=dict)
    started: set[int] = field(default_factory=set)
    killers: set[int] = field(default_factory=set)


def _run_pool(
    fn: Callable[[Any], Any],
    items: Sequence[tuple[int, Any]],
    backend: Backend,
    setup: Callable[..., None] | None,
    setup_args: tuple[Any, ...],
    lost: _LostJobs,
) -> Iterator[tuple[int, bool, Any]]:
    """One process pool over ``items`` (index, job): each finished job's outcome; the jobs a dead worker took with it go to ``lost``."""
    context = get_context("spawn")
    started = context.SimpleQueue()  # each worker puts (its process id, a job's index) on it as the job starts
    announced: list[tuple[int, int]] = []
    pool: ProcessPoolExecutor | None = None
    # The setup travels in a file of this machine, not in the pool's start-up arguments: starting a
    # worker waits until it has read those, and its imports on the way, one worker after another.
    handle, setup_file = tempfile.mkstemp(prefix="glovebox_setup_", suffix=".pickle")
    try:
        with os.fdopen(handle, "wb") as stream:
            pickle.dump((setup, setup_args), stream, protocol=pickle.HIGHEST_PROTOCOL)
        initializer: Callable[..., None] = _pool_worker_setup  # typeshed knows initializers of no arguments only
        pool = ProcessPoolExecutor(min(backend.workers, len(items)), context, initializer, (started, setup_file))
        futures = {pool.submit(_call_pickled, fn, item): item[0] for item in items}
        # Its processes by id, all spawned by now (one per submission up to the pool's size).
        workers = dict(getattr(pool, "_processes", {}))
        # A submission wakes the pool's watcher before it spawns its worker, so the watcher may
        # wait without the last worker among those it watches, and miss its death until another
        # job ends: wake it once more, now that all are there.
        wakeup = getattr(pool, "_executor_manager_thread_wakeup", None)
        if wakeup is not None:
            wakeup.wakeup()
        for future in as_completed(futures):
            while not started.empty():  # keep the pipe drained; the indices matter after a break
                announced.append(started.get())
            try:
                outcome = _unpickled(future.result())
            except BrokenProcessPool as error:  # a worker died: the pool, and with it every unfinished job
                lost.unfinished[futures[future]] = f"{type(error).__name__}: {error}"
                continue
            except Exception as error:  # the job would not pickle
                outcome = futures[future], False, (f"{type(error).__name__}: {error}", "between processes")
            yield outcome
        pool.shutdown()  # after a break: once the pool has stopped its other workers
        while not started.empty():
            announced.append(started.get())
    except BaseException:
        # Ctrl-C, or the driver's own error: stop the workers now rather than after their jobs.
        if pool is not None:
            for process in list((getattr(pool, "_processes", None) or {}).values()):
                process.terminate()
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        started.close()
        Path(setup_file).unlink(missing_ok=True)  # every worker has read it: the pool has stopped them all
    if lost.unfinished:
        lost.started = {index for _, index in announced}
        running = dict(announced)  # each worker's last job
        # The pool stops its other workers with SIGTERM; a worker that exited otherwise (even with
        # status 0) died of itself. One that died between jobs names a finished job: no killer.
        lost.killers = {
            running[pid]
            for pid, process in workers.items()
            if pid in running and process.exitcode not in (None, -signal.SIGTERM)
        }


def import_ray() -> Any:
    """The ``ray`` module, or :class:`BackendUnavailableError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise BackendUnavailableError(
            "--backend ray needs Ray: pip install 'glovebox[ray]' (or `make`, which installs every extra)"
        ) from None
    return ray


def _connect(ray: Any, backend: Backend) -> bool:
    """Join or start Ray unless this process already has; True if this call started it."""
    if ray.is_initialized():
        return False
    address = backend.address or os.environ.get("RAY_ADDRESS")
    try:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            # "local": a new instance even where another one runs on this machine
            ray.init(
                address="local",
                num_cpus=backend.workers * backend.cpus_per_job,
                include_dashboard=False,
                log_to_driver=False,
            )
    except ConnectionError as error:
        raise BackendUnavailableError(f"cannot join the Ray cluster at {address}: {error}") from None
    return True


#: The setup this Ray worker process has run (a key per run), so it runs once per process.
_RAY_SET_UP: set[str] = set()


def _ray_job(fn: Callable[[Any], Any], item: tuple[int, Any], holder: list[Any], key: str) -> tuple[int, bool, Any]:
    """One job in a Ray worker: the run's setup first if this process has not run it yet."""
    global _SETUP_FAILURE
    if key not in _RAY_SET_UP:
        import ray

        _SETUP_FAILURE = None  # another run's failed setup says nothing about this one's
        # The reference sits in a list so Ray does not fetch it for every task, only here.
        _worker_setup(*ray.get(holder[0]))
        _RAY_SET_UP.add(key)
    from ray import cloudpickle  # Ray's own pickler: results as Ray would carry them (closures too)

    return _call_pickled(fn, item, cloudpickle.dumps)


def _run_ray(
    fn: Callable[[Any], Any],
    jobs: Sequence[Any],
    backend: Backend,
    setup: Callable[..., None] | None,
    setup_args: tuple[Any, ...],
) -> Iterator[tuple[int, bool, Any]]:
    ray = import_ray()
    if not jobs:
        return
    started = _connect(ray, backend)
    pending: dict[Any, int] = {}
    try:
        task = ray.remote(num_cpus=backend.cpus_per_job, max_retries=backend.max_retries)(_ray_job)
        holder = [ray.put((setup, *setup_args))]
        key = uuid.uuid4().hex
        waiting = collections.deque(enumerate(jobs))

        def in_flight() -> int:
            """Jobs to keep submitted: a few per slot of the cluster as it is now (nodes may join)."""
            cpus = int(ray.cluster_resources().get("CPU", 1))
            return max(1, _IN_FLIGHT_PER_CPU * cpus // backend.cpus_per_job)

        def submit(target: int) -> None:
            while waiting and len(pending) < target:
                item = waiting.popleft()
                pending[task.remote(fn, item, holder, key)] = item[0]

        target = in_flight()
        submit(target)
        finished = 0
        while pending:
            (ref,), _ = ray.wait(list(pending), num_returns=1)
            index = pending.pop(ref)
            try:
                outcome = _unpickled(ray.get(ref))
            except ray.exceptions.RayError as error:  # the worker died more often than max_retries
                outcome = (index, False, (f"{type(error).__name__}: {str(error).splitlines()[0]}", "ray"))
            finished += 1
            if finished % _RESIZE_EVERY == 0:
                target = in_flight()
            submit(target)
            yield outcome
    except BaseException:
        if not started:
            # On a cluster this driver joined, its jobs would run on: stop them, and let their
            # cancellations land before the driver disconnects (a reply arriving while Ray's
            # client shuts down can crash it). A local instance goes whole with its shutdown.
            for ref in pending:
                ray.cancel(ref, force=True)
            if pending:
                ray.wait(list(pending), num_returns=len(pending), timeout=_CANCEL_WAIT_S)
        raise
    finally:
        if started:
            ray.shutdown()
