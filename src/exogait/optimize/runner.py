"""The two-step CMA-ES optimisation of the reflex parameters (paper sec. 3.1: its 29; a
controller variant's own parameters where it reads more).

pycma's ask/tell loop. Step 1 minimises J1 until a particle reaches J1 < 0 (it walked further
than psi); that particle starts step 2, which minimises J2 (see :mod:`.objective`). The run ends
when step 2 converges (pycma's own termination criteria, e.g. tolfun/tolx/tolstagnation) or at
the generation limit.

Interrupt safety. State is saved only at generation boundaries: :meth:`Optimizer.commit`
writes ``DIR/checkpoint.pkl`` (the CMA state, numpy's random state, the best particle, every
history row, the configuration and versions) atomically, with SIGINT / SIGTERM deferred until
it is done, and then ``history.csv`` and ``wall_time.csv`` from it. The checkpoint is the one
source of truth: a resumed run rewrites both files from it and removes temporaries left by a
kill, so Ctrl-C, SIGTERM or kill -9 at any instant, then ``--resume DIR``, gives the same
``history.csv``, ``best.params`` and ``best/`` as a run never interrupted. A new run's folder
starts with a generation-0 checkpoint. ``history.csv`` holds no timings (byte-comparable);
the wall time per generation is in ``wall_time.csv``.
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
from exogait.control.reflex import (
    PAPER_PARAM_NAMES,
    PARAM_NAMES,
    VARIANTS,
    complete_params,
    variant_param_names,
)
from exogait.errors import ExogaitError
from exogait.optimize import space

HISTORY_FIELDS = ["generation", "step", "best_J", "median_J", "best_J1", "best_J2", "J_vel",
                  "J_angle", "J_grf", "J_effort", "J_knee", "best_distance_m", "best_fell", "sigma",
                  "evaluations"]
#: with restarts (IPOP), step 2's CMA-ES also counts as converged once its steps are below this
#: fraction of the initial sigma (cma's ``tolx``): a search that has shrunk to a point
#: restarts instead of polishing it
RESTART_TOLX_FRACTION = 0.05
#: the columns of every run; an objective file's terms go between the two parts
BASE_FIELDS = ["generation", "step", "best_J", "median_J", "best_J1", "best_J2",
               "best_distance_m", "best_fell", "sigma", "evaluations"]
#: wall_time.csv: the run's cumulative wall time after each generation (not reproducible, so
#: kept out of history.csv)
WALL_FIELDS = ["generation", "wall_time_s"]
#: temporaries a killed writer can leave in a run folder (removed on resume)
_LEFTOVER_PREFIXES = (".checkpoint.pkl.", ".history.csv.", ".wall_time.csv.", ".config.json.",
                      ".best.params.", ".best.")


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
    #: Dask: how long to wait for a worker before failing, s
    worker_timeout: float = 300.0
    #: the objective file's name or path and its text (None: the paper's J2 with ``weights``,
    #: exactly as the first version computed it)
    objective: str | None = None
    objective_text: str | None = None
    #: scenario values set by dotted key (``--set``)
    overrides: dict[str, Any] | None = None
    #: IPOP restarts of step 2 (Auger & Hansen 2005): when step 2's CMA-ES converges, a new
    #: one starts from the best point so far with the initial sigma and twice the population,
    #: up to this many times (0: the paper's single run)
    restarts: int = 0
    #: the scenario's controller variant, which sets the parameters searched (None: read from
    #: the scenario, as for a checkpoint from before the field)
    variant: str | None = None

    def reseeds(self) -> bool:
        """Whether a condition of the objective changes each generation: fresh noise (D55) or
        a push at a new instant (D72)."""
        if self.objective_text is None:
            return False
        from exogait.optimize.objectives import objective_from_text

        obj = objective_from_text(self.objective_text, self.objective or "objective")
        return any(c.per_generation for c in obj.conditions)

    def popsize_of(self, restart: int) -> int:
        """The population of step 2 after ``restart`` restarts (doubling each time)."""
        return self.popsize * 2 ** restart

    def history_fields(self) -> list[str]:
        """history.csv's columns: the fixed ones, then one per objective term and condition."""
        extra = ["restart"] if self.restarts else []
        if self.objective_text is None:
            return list(HISTORY_FIELDS) + extra
        from exogait.optimize.objectives import objective_from_text

        obj = objective_from_text(self.objective_text, self.objective or "objective")
        cond = [f"J2_{c.name}" for c in obj.conditions] if len(obj.conditions) > 1 else []
        return BASE_FIELDS[:6] + obj.term_columns + cond + BASE_FIELDS[6:] + extra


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
    #: IPOP restarts of step 2 done so far
    restart: int = 0
    converged: bool = False
    stop_reason: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    #: the history rows of the generations so far (history.csv is written from these)
    history: list[dict[str, Any]] = field(default_factory=list)
    #: cumulative wall time after each generation, s (wall_time.csv)
    wall_times: list[float] = field(default_factory=list)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; a run's files are not
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


#: the variant of the shipped human scenarios before the placement variants (D52): a checkpoint
#: from before ``OptimizeConfig.variant`` whose scenario now names a variant with parameters of
#: its own resumes with it, as it ran
VARIANT_BEFORE_PLACEMENT = "gh2010"


def _resolve_variant(cfg: OptimizeConfig) -> None:
    """Fix ``cfg.variant`` for a config from before the field: the variant its overrides name
    (``--set controller.variant=...``: what it ran), else its scenario's."""
    if cfg.variant is not None:
        return
    from exogait.scenario import load_scenario

    over = cfg.overrides or {}
    ctl = over.get("controller")
    named = over.get("controller.variant", ctl.get("variant") if isinstance(ctl, dict) else None)
    if named is not None:
        if named not in VARIANTS:
            raise ExogaitError(f"checkpoint config: controller.variant = {named!r} is not one "
                               f"of {', '.join(VARIANTS)}")
        cfg.variant = str(named)
        return
    v = load_scenario(cfg.scenario, over).reflex_variant
    if variant_param_names(v) != PAPER_PARAM_NAMES:
        v = VARIANT_BEFORE_PLACEMENT
    cfg.variant = v


def run_overrides(cfg: OptimizeConfig) -> dict[str, Any]:
    """The run's scenario overrides with its controller variant pinned, so that a scenario
    file changed later does not change what a resumed run evaluates."""
    over = dict(cfg.overrides or {})
    if cfg.variant is not None:
        over["controller.variant"] = cfg.variant
    return over


def _active(cfg: OptimizeConfig) -> np.ndarray:
    """Indices of the parameters the run's controller variant reads (its search dimensions),
    and the initial posture's offsets when its scenario searches them (D71)."""
    from exogait.scenario import load_scenario

    _resolve_variant(cfg)
    offsets = load_scenario(cfg.scenario, run_overrides(cfg)).search_initial_offsets
    return space.active_indices(cfg.variant, initial_offsets=offsets)


def _new_es(x0: np.ndarray, cfg: OptimizeConfig, w0: np.ndarray, seed: int, step: int,
            restart: int = 0, active: np.ndarray | None = None):
    import cma

    lo, hi = space.normalised_bounds(w0, active)
    opts = {"popsize": cfg.popsize_of(restart), "seed": seed, "bounds": [lo, hi],
            "verbose": -9, "maxiter": 10**9, "tolfun": 1e-6, "tolstagnation": 200,
            # not with conditions that change each generation: the elite would keep the score
            # of its own generation's draws or push and be ranked on it against new ones (D55)
            "CMA_elitist": bool(step == 2 and cfg.elitist_step2 and not cfg.reseeds())}
    if step == 2 and cfg.restarts:
        opts["tolx"] = RESTART_TOLX_FRACTION * cfg.sigma
    return cma.CMAEvolutionStrategy(list(x0), cfg.sigma, opts)


class Optimizer:
    """One optimisation run writing into ``out``."""

    def __init__(self, cfg: OptimizeConfig, out: Path, executor: Any):
        self.cfg = cfg
        self.out = out
        self.executor = executor
        self.w0 = complete_params(cfg.init_params)
        self.active = _active(cfg)
        self.state = RunState(step=cfg.start_step)
        self.es = _new_es(np.zeros(len(self.active)), cfg, self.w0, cfg.seed, cfg.start_step,
                          active=self.active)

    # -- persistence -------------------------------------------------------------------------
    def checkpoint(self) -> None:
        """Commit the state of the last complete generation (see :meth:`commit`)."""
        self.commit()

    def commit(self, folder: Path | None = None) -> None:
        """Write checkpoint.pkl atomically, then history.csv and wall_time.csv from it.

        Called only between generations; SIGINT / SIGTERM wait until it is done. The
        checkpoint is written first: a kill before the two files are replaced leaves them one
        generation behind, and :meth:`resume` rewrites them from the checkpoint.
        """
        from exogait.interrupts import critical

        out = self.out if folder is None else folder
        payload = {"config": asdict(self.cfg), "state": asdict(self.state),
                   "es": self.es, "numpy_random_state": np.random.get_state(),
                   "versions": versions()}
        with critical():
            _atomic_write_bytes(out / "checkpoint.pkl", pickle.dumps(payload))
            self.write_tables(out)

    def write_tables(self, out: Path) -> None:
        """history.csv and wall_time.csv from the state (atomic each)."""
        _atomic_write_bytes(out / "history.csv",
                            _csv(self.cfg.history_fields(), self.state.history))
        walls = [{"generation": r["generation"], "wall_time_s": w}
                 for r, w in zip(self.state.history, self.state.wall_times, strict=False)]
        _atomic_write_bytes(out / "wall_time.csv", _csv(WALL_FIELDS, walls))

    @classmethod
    def resume(cls, out: Path, executor_factory, overrides: dict[str, Any]) -> Optimizer:
        try:
            payload = pickle.loads((out / "checkpoint.pkl").read_bytes())
        except FileNotFoundError:
            raise ExogaitError(f"{out}: no checkpoint.pkl to resume from") from None
        except IsADirectoryError:
            raise ExogaitError(f"{out / 'checkpoint.pkl'}: is a directory") from None
        except Exception as e:  # a damaged file: any unpickling error
            raise ExogaitError(f"{out / 'checkpoint.pkl'}: unreadable checkpoint "
                               f"({type(e).__name__})") from None
        try:
            cfg = OptimizeConfig(**payload["config"])
            state = RunState(**payload["state"])
        except (TypeError, KeyError) as e:
            raise ExogaitError(f"{out / 'checkpoint.pkl'}: not an exogait checkpoint ({e})") \
                from None
        for k, v in overrides.items():
            if v is not None:
                setattr(cfg, k, v)
        self = cls.__new__(cls)
        self.cfg = cfg
        self.out = out
        self.executor = executor_factory(cfg)
        self.w0 = complete_params(cfg.init_params)  # an older checkpoint's shorter w
        self.active = _active(cfg)
        self.state = state
        self.es = payload["es"]
        if len(self.active) != self.es.N:
            raise ExogaitError(f"{out / 'checkpoint.pkl'}: its search has {self.es.N} "
                               f"parameters, variant {cfg.variant!r} reads {len(self.active)}")
        np.random.set_state(payload["numpy_random_state"])
        remove_leftovers(out)
        if not state.history and state.generation > 0 and (out / "history.csv").exists():
            # a checkpoint from before the history moved into it: keep the file's rows
            state.history = _read_rows(out / "history.csv", state.generation)
            state.wall_times = [state.wall_time_s] * len(state.history)
        self.write_tables(out)  # the files a kill may have left a generation behind
        return self

    # -- the loop ----------------------------------------------------------------------------
    def jobs(self, xs: list[np.ndarray]) -> list[dict[str, Any]]:
        return [{"model": self.cfg.model, "scenario": self.cfg.scenario,
                 "params": space.to_params(x, self.w0, self.active).tolist(),
                 "duration": self.cfg.duration,
                 "mode": self.cfg.mode, "weights": self.cfg.weights,
                 "overrides": run_overrides(self.cfg), "objective_text": self.cfg.objective_text,
                 "objective_source": self.cfg.objective, "step": self.state.step,
                 "generation": self.state.generation + 1}  # the one being evaluated (D55)
                for x in xs]

    def generation(self) -> dict[str, Any]:
        """Ask, evaluate, tell; returns the history row (plus ``wall_time_s``).

        Changes the state in memory only: :meth:`commit` saves it. An interrupt in here
        loses this generation, never the last committed one.
        """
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
        row = {k: evals[i].get(k) for k in self.cfg.history_fields() if k.startswith("J")}
        row.update({"generation": st.generation, "step": st.step, "best_J": J[i],
                    "median_J": float(np.median(J)), "best_J1": evals[i].get("J1"),
                    "best_J2": evals[i].get("J2"),
                    "best_distance_m": evals[i].get("distance_m"),
                    "best_fell": evals[i].get("fell"), "sigma": float(self.es.sigma),
                    "evaluations": st.evaluations, "restart": st.restart})
        ok = [k for k in range(len(J)) if J[k] < 0.0
              and not (self.cfg.switch_requires_no_fall and evals[k].get("fell"))]
        if st.step == 1 and ok:
            # step 1 reached: the best such particle starts step 2 (a new CMA-ES there)
            k = min(ok, key=lambda j: J[j])
            st.step = 2
            st.step2_start_x = [float(v) for v in xs[k]]
            st.best_J = math.inf
            self.es = _new_es(np.array(xs[k]), self.cfg, self.w0, self.cfg.seed + 1, 2,
                              active=self.active)
        elif st.step == 2:
            stop = {k: v for k, v in self.es.stop().items() if k != "maxiter"}
            if stop and st.restart < self.cfg.restarts and st.best_x is not None:
                # IPOP: start again from the best point so far, wider and with more particles
                st.restart += 1
                self.es = _new_es(np.array(st.best_x), self.cfg, self.w0,
                                  self.cfg.seed + 1 + st.restart, 2, st.restart, self.active)
            elif stop:
                st.converged = True
                st.stop_reason = "converged: " + ", ".join(sorted(stop))
        st.wall_time_s += time.perf_counter() - t0
        row["wall_time_s"] = st.wall_time_s
        return row

    def run(self, progress=None) -> RunState:
        st = self.state
        while st.generation < self.cfg.max_generations and not st.converged:
            row = self.generation()
            wall = row.pop("wall_time_s")
            st.history.append({k: row.get(k) for k in self.cfg.history_fields()})
            st.wall_times.append(wall)
            self.commit()
            if progress is not None:
                progress(row, self)
        if not st.converged:
            st.stop_reason = f"generation limit ({self.cfg.max_generations})"
            self.commit()
        return st

    def best_params(self) -> dict[str, float]:
        x = self.state.best_x if self.state.best_x is not None else [0.0] * len(self.active)
        w = space.to_params(np.array(x), self.w0, self.active)
        return dict(zip(PARAM_NAMES, w.tolist(), strict=True))


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)


def _csv(fields: list[str], rows: list[dict[str, Any]]) -> bytes:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n", extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: _fmt(r.get(k)) for k in fields})
    return buf.getvalue().encode()


def _read_rows(path: Path, upto: int) -> list[dict[str, Any]]:
    with path.open() as f:
        return [r for r in csv.DictReader(f) if int(r["generation"]) <= upto]


def remove_leftovers(out: Path) -> None:
    """Remove temporary files and folders a killed writer left in the run folder ``out``."""
    import shutil

    from exogait.io.outdir import recover

    recover(out / "best")  # a two-rename replacement of best/ cut between its renames
    try:
        names = os.listdir(out)
    except OSError:
        return
    for n in names:
        if n.startswith(_LEFTOVER_PREFIXES):
            p = out / n
            if p.is_dir() and not p.is_symlink():
                shutil.rmtree(p, ignore_errors=True)
            else:
                try:
                    p.unlink()
                except OSError:
                    pass


def versions() -> dict[str, str]:
    import cma
    import numba

    return {"exogait": __version__, "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__, "cma": cma.__version__}


def write_config(out: Path, cfg: OptimizeConfig) -> None:
    data = {"config": asdict(cfg), "versions": versions(),
            "param_names": list(PARAM_NAMES)}
    _atomic_write_bytes(out / "config.json", (json.dumps(data, indent=2) + "\n").encode())
