"""Where the simulations of a generation run: a local process pool or a Dask cluster.

Both return results in the order of the jobs, so a run's outcome does not depend on the executor
or the number of workers. Each job is a candidate's deterministic simulations (one per
evaluation condition of the objective); a generation is split into contiguous chunks, one per
worker, each evaluated by one population call per condition (:func:`evaluate_chunk`).

* :class:`LocalExecutor`: a process pool on this machine (all cores by default). If a worker
  process dies, the pool is rebuilt and the generation's unfinished jobs are submitted again
  (up to :data:`LOCAL_ATTEMPTS` times, then :class:`EnvironmentFailure`). Workers die with
  their parent, whatever ends it (``prctl(PR_SET_PDEATHSIG)`` on Linux, and a watchdog thread
  polling the parent's pid everywhere), and write nothing to the parent's stdout/stderr (they
  are pointed at /dev/null), so a caller capturing exogait's output never waits on an orphan.
* :class:`DaskExecutor`: an existing ``dask.distributed`` scheduler (``tcp://host:port``). Dask
  re-runs the tasks of a worker that is lost mid-generation (``retries`` covers task failures
  too). With no worker, it waits with a message for up to ``worker_timeout`` s, then fails; a
  scheduler that dies, or a task that kills its workers beyond the retry budget, is an
  :class:`EnvironmentFailure` (exit status 3) with the last checkpoint intact. To spread a run
  over a SLURM or PBS cluster, start the scheduler and workers with dask-jobqueue
  (``SLURMCluster(...).scale(jobs=N)``) or ``dask scheduler`` / ``dask worker`` on the nodes,
  and pass the scheduler's address with ``--executor dask --scheduler``.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from exogait.errors import EnvironmentFailure, ExogaitError
from exogait.interrupts import critical

_CACHE: dict[tuple, Any] = {}
#: times a generation's unfinished jobs are submitted to a rebuilt pool after worker deaths
LOCAL_ATTEMPTS = 5
#: how often a worker's watchdog checks that its parent is alive, s
WATCHDOG_PERIOD_S = 0.5


def _setup(job: dict[str, Any]):
    """Model, the scenario of each condition, and the objective of a job (cached per worker)."""
    from exogait.model.loader import load_model
    from exogait.optimize.objectives import (
        condition_overrides,
        objective_from_text,
        with_weights,
    )
    from exogait.scenario import load_scenario

    over = job.get("overrides") or {}
    text = job.get("objective_text")
    key = (job["model"], job["scenario"], repr(sorted(over.items())), text,
           repr(sorted((job.get("weights") or {}).items())))
    if key not in _CACHE:
        model = load_model(job["model"])
        base = load_scenario(job["scenario"], over)
        if text is None:
            _CACHE[key] = (model, [base], None, 0.0)
        else:
            obj = objective_from_text(text, job.get("objective_source", "objective.toml"))
            if job.get("weights"):
                obj = with_weights(obj, job["weights"])
            import math

            grade = 100.0 * math.tan(base.slope)
            scens = [load_scenario(job["scenario"], {**over, **condition_overrides(c, grade)})
                     for c in obj.conditions]
            _CACHE[key] = (model, scens, obj, grade)
    model, scens, obj, grade = _CACHE[key]
    gen = job.get("generation")
    if obj is not None and gen is not None and any(c.per_generation for c in obj.conditions):
        # a condition with fresh noise (D55) or a moving push (D72): its scenario for this one
        scens = [load_scenario(job["scenario"],
                               {**over, **condition_overrides(c, grade, int(gen))})
                 if c.per_generation else sc
                 for sc, c in zip(scens, obj.conditions, strict=True)]
    return model, scens, obj


def _conditions(job, scens, obj):
    """The (scenario, duration) pairs a job is evaluated in: step 1 walks the first condition
    only (J1 asks for distance, not robustness); step 2 every condition of the objective."""
    if obj is None:
        return [(scens[0], job["duration"])]
    pairs = [(sc, c.duration or job["duration"]) for sc, c in
             zip(scens, obj.conditions, strict=True)]
    return pairs[:1] if job.get("step", 2) == 1 else pairs


def _evaluation(job, obj, model, scenario, res) -> dict[str, Any]:
    from exogait.optimize.objective import evaluate_summary
    from exogait.optimize.objectives import evaluate_terms

    if obj is None:
        return evaluate_summary(res.summary, res.objective_sums, scenario.slope,
                                scenario.target_speed, model.total_mass,
                                job.get("weights")).as_dict()
    return evaluate_terms(obj, res.summary, res.objective_sums, scenario.target_speed,
                          model.total_mass, model.human_mass)


def _combine(job, obj, evals: list[dict[str, Any]]) -> dict[str, Any]:
    from exogait.optimize.objectives import combine_conditions

    if obj is None or len(evals) == 1:
        return evals[0]
    sub = obj if job.get("step", 2) == 2 else None
    return combine_conditions(sub, evals) if sub is not None else evals[0]


def evaluate_job(job: dict[str, Any]) -> dict[str, Any]:
    """Simulate one parameter set in each condition; its objective values (runs in a worker)."""
    return evaluate_chunk([job])[0]


def evaluate_chunk(jobs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Evaluate candidates of one generation (same scenario, objective and settings).

    Each condition's candidates run in one population call (exogait.simulate_population, one
    thread: the executor spreads chunks over cores), bitwise as one at a time.
    """
    import numpy as np

    from exogait.optimize.objective import FAIL_PENALTY
    from exogait.simulation import simulate, simulate_population

    if not jobs:
        return []
    model, scens, obj = _setup(jobs[0])
    rm = obj.range_measures if obj is not None else ()
    params = [np.asarray(j["params"], dtype=np.float64) for j in jobs]
    per: list[list[dict[str, Any]]] = [[] for _ in jobs]
    for scen, dur in _conditions(jobs[0], scens, obj):
        try:
            results = simulate_population(model, scen, params, duration=dur,
                                          mode=jobs[0]["mode"], threads=1, range_measures=rm)
        except (FloatingPointError, ValueError, ZeroDivisionError):
            results = []
            for w in params:  # find which candidate broke, keep the others
                try:
                    results.append(simulate(model, scen, w, duration=dur, mode=jobs[0]["mode"],
                                            record=False, range_measures=rm))
                except (FloatingPointError, ValueError, ZeroDivisionError) as e:
                    results.append(e)
        for i, res in enumerate(results):
            if isinstance(res, Exception):
                per[i].append({"J1": FAIL_PENALTY, "J2": FAIL_PENALTY, "failed": True,
                               "fell": False, "error": str(res)})
            else:
                per[i].append(_evaluation(jobs[i], obj, model, scen, res))
    out = []
    for i, job in enumerate(jobs):
        if any(e.get("failed") and "error" in e for e in per[i]):
            out.append(next(e for e in per[i] if "error" in e))
        else:
            out.append(_combine(job, obj, per[i]))
    return out


def chunks(n: int, parts: int) -> list[tuple[int, int]]:
    """``parts`` contiguous index ranges covering range(n) (empty ones dropped)."""
    parts = max(1, min(parts, n))
    edges = [round(k * n / parts) for k in range(parts + 1)]
    return [(edges[k], edges[k + 1]) for k in range(parts) if edges[k + 1] > edges[k]]


def _die_with_parent(parent: int) -> None:
    """Make this process end when ``parent`` does (any cause, kill -9 included)."""
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            pr_set_pdeathsig = 1
            ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGKILL),
                                                    0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(1)

    def watch() -> None:  # the portable fallback
        while True:
            time.sleep(WATCHDOG_PERIOD_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="exogait-parent-watchdog", daemon=True).start()


def _quiet_streams() -> None:
    """Point fds 1 and 2 at /dev/null: a worker must not hold the parent's pipes."""
    try:
        null = os.open(os.devnull, os.O_RDWR)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.close(null)
    except OSError:
        pass


def _worker_init(parent: int) -> None:
    """Pool worker set-up: Ctrl-C is the parent's; SIGTERM is fatal (forked workers inherit
    the parent's Python handlers); die with the parent; no terminal output."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    _die_with_parent(parent)
    _quiet_streams()


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent (kept for callers of the old initializer)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalExecutor:
    """A pool of worker processes on this machine."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1
        self._pool: ProcessPoolExecutor | None = None

    def _get(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                             initializer=_worker_init,
                                             initargs=(os.getpid(),))
        return self._pool

    def map(self, jobs: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """Evaluate ``jobs`` (one generation) in order: one chunk per worker process."""
        if self.workers == 1:
            return evaluate_chunk(jobs)
        results: list[dict[str, Any] | None] = [None] * len(jobs)
        for _attempt in range(LOCAL_ATTEMPTS):
            pending = [c for c in chunks(len(jobs), self.workers)
                       if any(results[i] is None for i in range(*c))]
            if not pending:
                break
            # the pool forks its workers here; a signal raised inside the fork's after-fork
            # hooks would be dropped ("Exception ignored"), so it is deferred to the block's end
            with critical():
                pool = self._get()
                futs = {c: pool.submit(evaluate_chunk, jobs[c[0]:c[1]]) for c in pending}
            try:
                for c, f in futs.items():
                    results[c[0]:c[1]] = f.result()
            except BrokenProcessPool:
                # a worker died: keep what finished, rebuild the pool, resubmit the rest
                for c, f in futs.items():
                    if results[c[0]] is None and f.done() and not f.exception():
                        results[c[0]:c[1]] = f.result()
                self.close(kill=True)
        if any(r is None for r in results):
            self.close(kill=True)
            raise EnvironmentFailure(
                f"local worker processes died {LOCAL_ATTEMPTS} times in one generation (out of "
                f"memory? killed?); the last complete generation is checkpointed: --resume")
        return results  # type: ignore[return-value]

    def close(self, kill: bool = False) -> None:
        """Shut the pool down; ``kill``: at once, killing running workers (interrupts)."""
        if self._pool is None:
            return
        pool, self._pool = self._pool, None
        if kill:
            for p in list(getattr(pool, "_processes", {}).values()):
                try:
                    p.kill()
                except (OSError, AttributeError):
                    pass
            pool.shutdown(wait=False, cancel_futures=True)
        else:
            pool.shutdown(wait=True, cancel_futures=True)


def _dask_lost(scheduler: str, e: BaseException) -> EnvironmentFailure:
    what = type(e).__name__
    msg = str(e).strip().splitlines()[0][:160] if str(e).strip() else ""
    return EnvironmentFailure(f"--scheduler {scheduler}: lost the Dask cluster ({what}"
                              f"{': ' + msg if msg else ''}); the last complete generation "
                              f"is checkpointed: --resume when the cluster is back")


class DaskExecutor:
    """Evaluate on an existing Dask cluster."""

    def __init__(self, scheduler: str | None, retries: int = 3, worker_timeout: float = 300.0):
        try:
            from distributed import Client
        except ImportError:
            raise ExogaitError("--executor dask needs the 'distributed' package "
                               "(pip install distributed)") from None
        if not scheduler:
            raise ExogaitError("--executor dask needs --scheduler tcp://HOST:PORT")
        self.scheduler = scheduler
        self.worker_timeout = float(worker_timeout)
        import logging

        # distributed logs its reconnection attempts as multi-line errors on stderr; exogait
        # reports a lost cluster itself, in one line
        for name in ["distributed", *logging.root.manager.loggerDict]:
            if name.startswith("distributed"):
                logging.getLogger(name).setLevel(logging.CRITICAL)
        try:
            self.client = Client(scheduler, timeout=min(30.0, self.worker_timeout))
        except (ValueError, TypeError) as e:
            raise ExogaitError(f"--scheduler {scheduler}: not a scheduler address "
                               f"({_first(e)})") from None
        except Exception as e:  # OSError, TimeoutError, CommClosedError: nobody answers
            raise EnvironmentFailure(f"--scheduler {scheduler}: cannot connect "
                                     f"({type(e).__name__}: {_first(e)})") from None
        self.retries = retries

    def _n_workers(self) -> int:
        return len(self.client.nthreads())

    def _wait_for_workers(self) -> None:
        if self._n_workers() > 0:
            return
        print(f"exogait: waiting for Dask workers at {self.scheduler} (up to "
              f"{self.worker_timeout:g} s, --worker-timeout) ...", file=sys.stderr, flush=True)
        try:
            self.client.wait_for_workers(1, timeout=self.worker_timeout)
        except TimeoutError:
            raise EnvironmentFailure(f"--scheduler {self.scheduler}: no Dask worker within "
                                     f"{self.worker_timeout:g} s (--worker-timeout); the last "
                                     f"complete generation is checkpointed: --resume") from None

    def map(self, jobs: list[dict[str, Any]]) -> list[dict[str, Any]]:
        import asyncio

        from distributed import wait

        try:
            self._wait_for_workers()
            # a task carries a chunk of the generation: one per worker thread
            spans = chunks(len(jobs), max(1, sum(self.client.nthreads().values())))
            futs = self.client.map(evaluate_chunk, [jobs[a:b] for a, b in spans], pure=False,
                                   retries=self.retries)
            since: float | None = None
            while True:
                try:
                    wait(futs, timeout=1.0)
                    break
                except TimeoutError:
                    pass
                if self._n_workers() > 0:
                    since = None
                    continue
                now = time.monotonic()
                if since is None:
                    since = now
                    print(f"exogait: no Dask worker left at {self.scheduler}; waiting up to "
                          f"{self.worker_timeout:g} s (--worker-timeout) ...", file=sys.stderr,
                          flush=True)
                elif now - since > self.worker_timeout:
                    raise EnvironmentFailure(
                        f"--scheduler {self.scheduler}: no Dask worker for "
                        f"{self.worker_timeout:g} s (--worker-timeout); the last complete "
                        f"generation is checkpointed: --resume")
            return [e for part in self.client.gather(futs) for e in part]
        except ExogaitError:
            raise
        except (Exception, asyncio.CancelledError) as e:  # CancelledError: a BaseException
            from distributed import KilledWorker

            if isinstance(e, KilledWorker):
                raise EnvironmentFailure(f"--scheduler {self.scheduler}: a simulation killed "
                                         f"its Dask workers {self.retries + 1} times; the last "
                                         f"complete generation is checkpointed") from None
            if _is_cluster_failure(e):
                raise _dask_lost(self.scheduler, e) from None
            raise

    def close(self, kill: bool = False) -> None:
        try:
            self.client.close(timeout=5 if kill else 30)
        except Exception:  # a dead scheduler: nothing left to close
            pass


def _is_cluster_failure(e: BaseException) -> bool:
    import asyncio
    import concurrent.futures

    return isinstance(e, OSError | TimeoutError | asyncio.CancelledError
                      | concurrent.futures.CancelledError) or type(e).__name__ in (
        "CommClosedError", "FutureCancelledError", "CancelledError")


def _first(e: BaseException) -> str:
    s = str(e).strip().splitlines()
    return s[0][:160] if s else ""
