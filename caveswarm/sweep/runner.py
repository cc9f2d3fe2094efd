"""Run a sweep: the pending runs on a local process pool or as Ray tasks, results to the store.

Every run goes through `execute` in a worker process, whichever the backend, so both give the
same metrics for the same scenarios: a run is a pure function of its resolved scenario (whose
seed drives every random stream), and nothing here seeds or reads global random state.
Only this process writes the database, one committed row per finished run, so killing the sweep
loses at most the runs in flight; running it again skips the runs already stored.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import itertools
import multiprocessing
import os
import select
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from caveswarm.config import Scenario
from caveswarm.errors import ConfigError
from caveswarm.sweep.grid import Run, Sweep
from caveswarm.sweep.store import Store

BACKENDS = ("local", "ray")
# Runs queued per worker beyond the one it is running: keeps workers busy without handing a
# backend the whole sweep (memory, and a prompt stop).
_QUEUE_PER_WORKER = 2
# Ray runs a task again once if its worker dies; the local pool does the same (`run_local`).
_RAY_MAX_RETRIES = 1
_ERROR_CHARS = 4000

_NO_RAY = 'needs Ray: pip install "caveswarm[ray]" (or "ray>=2.9", core only)'

Task = tuple[str, str, dict[str, Any], list[str] | None]
"""(run target "module:function", run key, resolved scenario dict, metrics to keep or None)."""


@dataclass(frozen=True)
class SweepSummary:
    """What one invocation did: runs in the sweep, already done, run now (ok/failed), wall time."""

    name: str
    db: Path
    total: int
    skipped: int
    ok: int
    failed: int
    wall_s: float
    errors: list[tuple[int, str]]

    @property
    def ran(self) -> int:
        return self.ok + self.failed


@functools.lru_cache(maxsize=16)
def resolve_target(target: str) -> Callable[[Scenario], Mapping[str, Any]]:
    """The function named by ``"package.module:function"`` (ConfigError if it cannot be had)."""
    module_name, _, func_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError("run", target, f"cannot import {module_name} ({exc})") from None
    func = getattr(module, func_name, None)
    if not callable(func):
        raise ConfigError("run", target, f"{module_name} has no function {func_name}")
    return func


def execute(
    target: str, key: str, scenario: dict[str, Any], metrics: list[str] | None
) -> dict[str, Any]:
    """Run one scenario in this process and return its result; never raises for a bad run.

    Returns {key, status ("ok" | "failed"), metrics, error, started_at (epoch s), duration_s,
    worker}. Metrics are checked to be plain JSON values here, so a bad return value is blamed
    on the run that produced it.
    """
    started_at = time.time()
    t0 = time.perf_counter()
    values: dict[str, Any] = {}
    error = None
    try:
        out = resolve_target(target)(Scenario.from_dict(scenario))
        values = _select(out, metrics, target)
    except Exception as exc:  # a failing run is data, not a reason to stop the sweep
        tb = traceback.format_exc(limit=-8)
        error = f"{type(exc).__name__}: {exc}\n{tb}"[:_ERROR_CHARS]
        values = {}
    return {
        "key": key,
        "status": "ok" if error is None else "failed",
        "metrics": values,
        "error": error,
        "started_at": started_at,
        "duration_s": time.perf_counter() - t0,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }


def _select(out: Any, metrics: list[str] | None, target: str) -> dict[str, Any]:
    if not isinstance(out, Mapping):
        raise TypeError(f"{target} returned {type(out).__name__}, not a dict of metrics")
    names = list(out) if metrics is None else metrics
    missing = [m for m in names if m not in out]
    if missing:
        raise ValueError(f"{target} returned no metric {missing} (it returned {sorted(out)})")
    return {str(m): _plain(out[m], m) for m in names}


def _plain(value: Any, name: str) -> Any:
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        value = value.tolist()
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_plain(v, name) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v, name) for k, v in value.items()}
    raise TypeError(f"metric {name!r} is a {type(value).__name__}, not a number, string or list")


def _failure(key: str, message: str) -> dict[str, Any]:
    return {
        "key": key,
        "status": "failed",
        "metrics": {},
        "error": message,
        "started_at": None,
        "duration_s": None,
        "worker": None,
    }


# --- backends ---------------------------------------------------------------------------------
def run_local(tasks: Iterable[Task], workers: int) -> Iterator[dict[str, Any]]:
    """Results of `tasks` from a pool of `workers` processes, in completion order.

    A worker that dies (a crash, the OOM killer) breaks the whole pool and every run in it. The
    runs that were in flight are then suspects: each is run again alone in a new pool, so only
    the run that kills its worker a second time is recorded failed.
    """
    pending = iter(tasks)
    first = next(pending, None)
    if first is None:
        return
    pending = itertools.chain([first], pending)
    ctx = _mp_context(first[0])
    full = workers * (1 + _QUEUE_PER_WORKER)
    suspects: set[str] = set()
    retry: list[Task] = []
    while True:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx,
                                   initializer=die_with, initargs=(os.getpid(),))  # fmt: skip
        in_flight: dict[Future, Task] = {}
        broken = False
        try:
            while True:
                while not broken:
                    isolate = bool(retry) or any(t[1] in suspects for t in in_flight.values())
                    if len(in_flight) >= (1 if isolate else full):
                        break
                    task = retry.pop(0) if retry else next(pending, None)
                    if task is None:
                        break
                    in_flight[pool.submit(execute, *task)] = task
                if not in_flight:
                    break
                done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                for fut in done:
                    task = in_flight.pop(fut)
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        if task[1] in suspects:  # it ran alone: it is the one
                            yield _failure(
                                task[1],
                                "the worker process died running this run "
                                "twice (a crash, or out of memory)",
                            )
                        else:
                            suspects.add(task[1])
                            retry.append(task)
                        continue
                    yield result
        except BaseException:
            # Ctrl-C, or the consumer stopped: do not wait for runs whose results nobody wants.
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown(wait=not broken, cancel_futures=True)
        if not broken:
            return


def die_with(sweep_pid: int) -> None:
    """Worker initializer: end this worker when the sweep process `sweep_pid` ends, however it
    ends (kill -9 included), so that no worker runs on, orphaned, for minutes.

    The worker's parent is the fork server, not the sweep, so the kernel's parent-death signal
    (`prctl(PR_SET_PDEATHSIG)`) is set for the case where the server goes, and a watchdog
    thread waits on the sweep process itself (a pidfd becomes readable when it exits; where
    there is none, its pid is polled). The fork server ends by itself once the sweep is gone
    (it reads EOF from the sweep), and the resource tracker once no process holds its pipe.
    """
    _parent_death_signal()
    threading.Thread(target=_watch, args=(sweep_pid,), name="caveswarm-watchdog",
                     daemon=True).start()  # fmt: skip


def _parent_death_signal() -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # no libc symbol: the watchdog alone
        pass


def _watch(pid: int) -> None:
    try:
        fd = os.pidfd_open(pid)
    except ProcessLookupError:
        os.kill(os.getpid(), signal.SIGKILL)  # the sweep is already gone
        return
    except (AttributeError, OSError):  # no pidfd (old kernel, not Linux): poll the pid
        while _alive(pid):
            time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGKILL)
        return
    select.select([fd], [], [])  # readable once the process has exited
    os.kill(os.getpid(), signal.SIGKILL)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _mp_context(target: str) -> multiprocessing.context.BaseContext:
    """Worker processes forked from a clean server that has caveswarm and the run function
    imported: not plain fork, since a forked child inherits the parent's threads (tqdm's monitor,
    Ray, embree) in whatever state they were in; not spawn, which pays the imports (about a
    second) for every worker of every pool. Spawn where there is no forkserver (Windows)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    # Only read when the server starts (once per process); later pools fork from it as it is.
    ctx.set_forkserver_preload(["caveswarm.sweep.runner", target.partition(":")[0]])
    return ctx


def run_ray(
    tasks: Iterable[Task], workers: int | None, address: str | None
) -> Iterator[dict[str, Any]]:
    """Results of `tasks` as Ray tasks on the cluster at `address`, or a local one."""
    try:
        import ray
    except ImportError:
        raise ConfigError("--backend", "ray", _NO_RAY) from None
    started = False
    if not ray.is_initialized():
        kwargs: dict[str, Any] = {
            "include_dashboard": False,
            "logging_level": "ERROR",
            "log_to_driver": False,
        }
        try:
            if address:
                ray.init(address=address, **kwargs)
            else:
                # The driver's import path goes with the local cluster's workers, so a run
                # function importable here is importable there.
                env = {"PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
                ray.init(num_cpus=workers, runtime_env={"env_vars": env}, **kwargs)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            raise ConfigError("--address", address, f"cannot start or reach Ray ({exc})") from None
        started = True
    try:
        cap = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        remote = ray.remote(num_cpus=1, max_retries=_RAY_MAX_RETRIES)(execute)
        pending = iter(tasks)
        in_flight: dict[Any, Task] = {}
        while True:
            while len(in_flight) < cap * (1 + _QUEUE_PER_WORKER):
                task = next(pending, None)
                if task is None:
                    break
                in_flight[remote.remote(*task)] = task
            if not in_flight:
                break
            ready, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in ready:
                task = in_flight.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as exc:
                    yield _failure(task[1], f"Ray could not run the task: {exc}"[:_ERROR_CHARS])
    finally:
        if started:
            ray.shutdown()


# --- the sweep --------------------------------------------------------------------------------
def pending_runs(sweep: Sweep, statuses: Mapping[str, str], retry_failed: bool) -> list[Run]:
    """Runs still to do: not stored, or stored as failed when `retry_failed`."""
    todo = []
    for run in sweep.runs():
        status = statuses.get(run.key)
        if status is None or (retry_failed and status == "failed"):
            todo.append(run)
    return todo


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def check_options(
    backend: str, workers: int | None, limit: int | None, address: str | None
) -> None:
    """ConfigError naming the first bad option of `run_sweep`."""
    if backend not in BACKENDS:
        raise ConfigError("--backend", backend, f"must be one of {', '.join(BACKENDS)}")
    if workers is not None and workers < 1:
        raise ConfigError("--workers", workers, "must be >= 1")
    if limit is not None and limit < 0:
        raise ConfigError("--limit", limit, "must be >= 0")
    if address and backend != "ray":
        raise ConfigError("--address", address, "only with --backend ray")
    if backend == "ray" and importlib.util.find_spec("ray") is None:
        raise ConfigError("--backend", backend, _NO_RAY)


def run_sweep(
    sweep: Sweep,
    db: str | Path,
    workers: int | None = None,
    backend: str = "local",
    address: str | None = None,
    limit: int | None = None,
    retry_failed: bool = False,
    progress: bool = True,
) -> SweepSummary:
    """Run the sweep's pending runs (at most `limit`) and store each result as it arrives."""
    check_options(backend, workers, limit, address)
    resolve_target(sweep.run)  # fail now, in one line, rather than once per run in the workers
    t0 = time.perf_counter()
    with Store(db) as store:
        code = store.begin_sweep(sweep.definition(), {r.key: r.index for r in sweep.runs()})
        todo = pending_runs(sweep, store.statuses(), retry_failed)
        total = len(sweep.runs())
        skipped = total - len(todo)
        if limit is not None:
            todo = todo[:limit]
        by_key = {run.key: run for run in todo}
        tasks = ((sweep.run, r.key, r.scenario, sweep.metrics) for r in todo)
        if backend == "local":
            n = min(workers or default_workers(), max(1, len(todo)))
            results = run_local(tasks, n)
        else:
            results = run_ray(tasks, workers, address)
        ok = failed = 0
        errors: list[tuple[int, str]] = []
        bar = _progress(len(todo), sweep.name, progress and bool(todo))
        try:
            for result in results if todo else ():
                run = by_key[result["key"]]
                store.record(result, run.params, run.index, run.scenario, code)
                if result["status"] == "ok":
                    ok += 1
                else:
                    failed += 1
                    errors.append((run.index, (result["error"] or "").splitlines()[0]))
                bar.update(1)
                bar.set_postfix(ok=ok, failed=failed, refresh=False)
        finally:
            bar.close()
            close = getattr(results, "close", None)
            if close is not None:
                close()  # stop the backend now (Ctrl-C): runs in flight are lost, stored ones kept
    return SweepSummary(
        name=sweep.name,
        db=Path(db),
        total=total,
        skipped=skipped,
        ok=ok,
        failed=failed,
        wall_s=time.perf_counter() - t0,
        errors=errors,
    )


def _progress(total: int, name: str, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=name,
        unit="run",
        file=sys.stderr,
        disable=not enabled,
        dynamic_ncols=True,
        smoothing=0.1,
        mininterval=0.2,
    )
