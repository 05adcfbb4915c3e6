"""The two-step CMA-ES optimisation of the 29 reflex parameters (paper sec. 3.1).

pycma's ask/tell loop. Step 1 minimises J1 until a particle reaches J1 < 0 (it walked further
than psi); that particle starts step 2, which minimises J2 (see :mod:`.objective`). Every
generation appends a row to ``DIR/history.csv`` and writes an atomic checkpoint
(``DIR/checkpoint.pkl``: the CMA state, numpy's random state, the best particle, the
configuration and versions), so ``--resume DIR`` continues exactly where a killed run stopped and
reaches the same result as a run never killed. The run ends when step 2 converges (pycma's own
termination criteria, e.g. tolfun/tolx/tolstagnation) or at the generation limit.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import pickle
import platform
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exogait import __version__
from exogait.control.reflex import PARAM_NAMES
from exogait.errors import ExogaitError
from exogait.optimize import space

HISTORY_FIELDS = ["generation", "step", "best_J", "median_J", "best_J1", "best_J2", "J_vel",
                  "J_angle", "J_grf", "J_effort", "J_knee", "best_distance_m", "best_fell", "sigma",
                  "evaluations", "wall_time_s"]


@dataclass
class OptimizeConfig:
    """Everything that defines an optimisation run (saved in the checkpoint)."""

    scenario: str
    model: str
    init_params: list[float]
    init_source: str
    popsize: int = 13
    sigma: float = 0.01
    max_generations: int = 100
    seed: int = 1
    start_step: int = 1
    duration: float | None = None
    mode: str = "fast"
    workers: int = 0
    executor: str = "local"
    scheduler: str | None = None
    #: switch to step 2 only on a particle that reached J1 < 0 without falling (the paper
    #: switches on J1 < 0 alone; a particle that fell just after psi is a poor start for J2,
    #: whose fall penalty is flat)
    switch_requires_no_fall: bool = True
    #: elitist CMA-ES in step 2 (keeps the best particle in the population), so a rare
    #: non-falling particle is not lost to the flat fall penalty of J2
    elitist_step2: bool = True
    #: weights of J2's terms (exogait.optimize.objective.WEIGHTS with overrides)
    weights: dict[str, float] | None = None


@dataclass
class RunState:
    """Mutable state of a run (checkpointed every generation)."""

    generation: int = 0
    step: int = 1
    evaluations: int = 0
    wall_time_s: float = 0.0
    best_x: list[float] | None = None
    best_J: float = math.inf
    best_eval: dict[str, Any] | None = None
    step2_start_x: list[float] | None = None
    converged: bool = False
    stop_reason: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _new_es(x0: np.ndarray, cfg: OptimizeConfig, w0: np.ndarray, seed: int, step: int):
    import cma

    lo, hi = space.normalised_bounds(w0)
    opts = {"popsize": cfg.popsize, "seed": seed, "bounds": [lo, hi], "verbose": -9,
            "maxiter": 10**9, "tolfun": 1e-6, "tolstagnation": 200,
            "CMA_elitist": bool(step == 2 and cfg.elitist_step2)}
    return cma.CMAEvolutionStrategy(list(x0), cfg.sigma, opts)


class Optimizer:
    """One optimisation run writing into ``out``."""

    def __init__(self, cfg: OptimizeConfig, out: Path, executor: Any):
        self.cfg = cfg
        self.out = out
        self.executor = executor
        self.w0 = np.array(cfg.init_params)
        self.state = RunState(step=cfg.start_step)
        self.es = _new_es(np.zeros(len(PARAM_NAMES)), cfg, self.w0, cfg.seed, cfg.start_step)

    # -- persistence -------------------------------------------------------------------------
    def checkpoint(self) -> None:
        payload = {"config": asdict(self.cfg), "state": asdict(self.state),
                   "es": self.es, "numpy_random_state": np.random.get_state(),
                   "versions": versions()}
        _atomic_write_bytes(self.out / "checkpoint.pkl", pickle.dumps(payload))

    @classmethod
    def resume(cls, out: Path, executor_factory, overrides: dict[str, Any]) -> Optimizer:
        try:
            payload = pickle.loads((out / "checkpoint.pkl").read_bytes())
        except FileNotFoundError:
            raise ExogaitError(f"{out}: no checkpoint.pkl to resume from") from None
        except (pickle.UnpicklingError, EOFError, AttributeError) as e:
            raise ExogaitError(f"{out / 'checkpoint.pkl'}: unreadable checkpoint ({e})") from None
        cfg = OptimizeConfig(**payload["config"])
        for k, v in overrides.items():
            if v is not None:
                setattr(cfg, k, v)
        self = cls.__new__(cls)
        self.cfg = cfg
        self.out = out
        self.executor = executor_factory(cfg)
        self.w0 = np.array(cfg.init_params)
        self.state = RunState(**payload["state"])
        self.es = payload["es"]
        np.random.set_state(payload["numpy_random_state"])
        return self

    def _append_history(self, row: dict[str, Any]) -> None:
        path = self.out / "history.csv"
        # rewrite atomically: keep rows of generations before this one (a resumed run may
        # have rows written after its last checkpoint)
        rows: list[dict[str, str]] = []
        if path.exists():
            with path.open() as f:
                rows = [r for r in csv.DictReader(f) if int(r["generation"]) < row["generation"]]
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=HISTORY_FIELDS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow(r)
        w.writerow({k: _fmt(row[k]) for k in HISTORY_FIELDS})
        _atomic_write_bytes(path, buf.getvalue().encode())

    # -- the loop ----------------------------------------------------------------------------
    def jobs(self, xs: list[np.ndarray]) -> list[dict[str, Any]]:
        return [{"model": self.cfg.model, "scenario": self.cfg.scenario,
                 "params": space.to_params(x, self.w0).tolist(), "duration": self.cfg.duration,
                 "mode": self.cfg.mode, "weights": self.cfg.weights} for x in xs]

    def generation(self) -> dict[str, Any]:
        """Ask, evaluate, tell; returns the history row."""
        st = self.state
        t0 = time.perf_counter()
        xs = self.es.ask()
        evals = self.executor.map(self.jobs(xs))
        key = "J1" if st.step == 1 else "J2"
        J = [float(e[key]) if math.isfinite(float(e[key])) else 1e4 for e in evals]
        self.es.tell(xs, J)
        st.generation += 1
        st.evaluations += len(xs)
        i = int(np.argmin(J))
        if J[i] < st.best_J:
            st.best_J = J[i]
            st.best_x = [float(v) for v in xs[i]]
            st.best_eval = evals[i]
        row = {"generation": st.generation, "step": st.step, "best_J": J[i],
               "median_J": float(np.median(J)), "best_J1": evals[i].get("J1"),
               "best_J2": evals[i].get("J2"), "J_vel": evals[i].get("J_vel"),
               "J_angle": evals[i].get("J_angle"), "J_grf": evals[i].get("J_grf"),
               "J_effort": evals[i].get("J_effort"), "J_knee": evals[i].get("J_knee"),
               "best_distance_m": evals[i].get("distance_m"),
               "best_fell": evals[i].get("fell"), "sigma": float(self.es.sigma),
               "evaluations": st.evaluations}
        ok = [k for k in range(len(J)) if J[k] < 0.0
              and not (self.cfg.switch_requires_no_fall and evals[k].get("fell"))]
        if st.step == 1 and ok:
            # step 1 reached: the best such particle starts step 2 (a new CMA-ES there)
            k = min(ok, key=lambda j: J[j])
            st.step = 2
            st.step2_start_x = [float(v) for v in xs[k]]
            st.best_J = math.inf
            self.es = _new_es(np.array(xs[k]), self.cfg, self.w0, self.cfg.seed + 1, 2)
        elif st.step == 2:
            stop = {k: v for k, v in self.es.stop().items() if k != "maxiter"}
            if stop:
                st.converged = True
                st.stop_reason = "converged: " + ", ".join(sorted(stop))
        st.wall_time_s += time.perf_counter() - t0
        row["wall_time_s"] = st.wall_time_s
        return row

    def run(self, progress=None) -> RunState:
        st = self.state
        while st.generation < self.cfg.max_generations and not st.converged:
            row = self.generation()
            self._append_history(row)
            self.checkpoint()
            if progress is not None:
                progress(row, self)
        if not st.converged:
            st.stop_reason = f"generation limit ({self.cfg.max_generations})"
            self.checkpoint()
        return st

    def best_params(self) -> dict[str, float]:
        x = self.state.best_x if self.state.best_x is not None else [0.0] * len(PARAM_NAMES)
        w = space.to_params(np.array(x), self.w0)
        return dict(zip(PARAM_NAMES, w.tolist(), strict=True))


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def versions() -> dict[str, str]:
    import cma
    import numba

    return {"exogait": __version__, "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__, "cma": cma.__version__}


def write_config(out: Path, cfg: OptimizeConfig) -> None:
    data = {"config": asdict(cfg), "versions": versions(),
            "param_names": list(PARAM_NAMES)}
    _atomic_write_bytes(out / "config.json", (json.dumps(data, indent=2) + "\n").encode())
