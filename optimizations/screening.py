"""Helpers of the scripts in this folder (run them from the repository root: ``python
optimizations/NAME.py``, which puts this folder on the path): scoring a draw of some reflex
parameters the way step 2 of ``exogait optimize`` would, one-parameter changes given as
arguments (``human19-scan.py``, ``human20-slope-landings.py``) (``human5-screen.py``,
``human6-screen.py``), the scenario a record ran (``cadence_cost.py``) and its best gait
simulated again (``record_card.py``)."""

import json
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

import exogait
from exogait.control import reflex as rf
from exogait.model.loader import default_model_path
from exogait.optimize.executors import evaluate_job
from exogait.optimize.objectives import load_objective
from exogait.optimize.runner import OptimizeConfig, _active, run_overrides
from exogait.simulation import load_params


def scorer(scenario: str, objective: str, variant: str, params: str | None = None,
           weights: dict[str, float] | None = None, overrides: dict | None = None
           ) -> tuple[np.ndarray, Callable[[dict[str, float]], dict]]:
    """The start set and a function scoring it with some parameters changed.

    The scenario runs with neural delays on, the controller ``variant`` and any further
    ``overrides`` (dotted scenario keys, as ``exogait optimize --set``); ``params`` is a
    parameter file or set name (default: the scenario's set); ``weights`` replace terms'
    weights as ``exogait optimize --weight`` does. The function takes a mapping name -> value,
    sets those in a copy of the start set and returns ``evaluate_job``'s result (``J2``, each
    term, ``fell`` when any condition fell) for 20 s per condition.
    """
    over = {"controller.variant": variant, "controller.delays": True, **(overrides or {})}
    s = exogait.load_scenario(scenario, over)
    w0, _ = load_params(params or scenario, s)
    obj = load_objective(objective)

    def j2(change: dict[str, float]) -> dict:
        w = w0.copy()
        for k, v in change.items():
            w[rf.PARAM_NAMES.index(k)] = v
        job = {"model": str(default_model_path()), "scenario": str(Path(s.source).resolve()),
               "params": w.tolist(), "duration": 20.0, "mode": "fast", "weights": weights,
               "overrides": over, "objective_text": obj.text, "objective_source": objective,
               "step": 2}
        return evaluate_job(job)

    return w0, j2


def parameter_changes(args: list[str], script: str, usage: str) -> list[tuple[str, float]]:
    """``NAME F F NAME F`` -> ``[(NAME, F), (NAME, F), (NAME, F)]``: one-parameter changes of a
    reflex set (each factor multiplies that parameter), as a script's arguments; a bad argument
    exits with a one-line message naming ``script`` (``usage`` when none is given)."""
    out, name, n_factors = [], None, 0
    for a in args:
        try:
            f = float(a)
        except ValueError:
            if a not in rf.PARAM_NAMES:
                sys.exit(f"{script}: {a!r} is neither a factor nor a reflex parameter")
            if name is not None and n_factors == 0:
                sys.exit(f"{script}: {name} has no factor\n{usage}")
            name, n_factors = a, 0
            continue
        if name is None:
            sys.exit(usage)
        out.append((name, f))
        n_factors += 1
    if name is not None and n_factors == 0:
        sys.exit(f"{script}: {name} has no factor\n{usage}")
    return out


def conditions_text(result: dict) -> str:
    """J2 of each condition of a ``scorer`` result, as ``name value, ...``."""
    return ", ".join(f"{k[3:]} {v:.3f}" for k, v in result.items() if k.startswith("J2_"))


def record_scenario(folder: Path) -> tuple[str, dict, str]:
    """A record's scenario name, its scenario overrides (controller variant included) and its
    objective name, from its ``config.json``."""
    cfg = json.loads((folder / "config.json").read_text())["config"]
    run = OptimizeConfig(**cfg)
    over = run_overrides(run) if run.variant else dict(run.overrides or {})
    if not run.variant:  # a run from before the field: its variant as a resume resolves it
        _active(run)
        over["controller.variant"] = run.variant
    return Path(cfg["scenario"]).stem, over, Path(cfg.get("objective") or "").stem


def record_best(folder: Path):
    """A record's scenario (loaded), its name and overrides, and its ``best.params``."""
    name, over, _ = record_scenario(folder)
    scen = exogait.load_scenario(name, over)
    w, _ = exogait.load_params(str(folder / "best.params"), scen)
    return scen, name, over, w


def simulate_best(folder: Path, model, duration: float = 20.0):
    """A record's ``best.params`` simulated again in the scenario it ran.

    Returns ``(scenario name, scenario overrides, reflex parameters, SimResult)``.
    """
    scen, name, over, w = record_best(folder)
    return name, over, w, exogait.simulate(model, scen, w, duration=duration)


def changed_sets(w0: np.ndarray, variant: str, rel: float, n: int, seed: int) -> list[np.ndarray]:
    """``w0`` and ``n`` random changes of it (``human28-slope-*.py``): each parameter that
    ``variant`` searches moved by ``rel`` times its search-space scale and a standard normal
    draw, as a CMA-ES sample at sigma = ``rel`` around ``w0``."""
    from exogait.optimize.space import scales
    active = [rf.PARAM_NAMES.index(name) for name in rf.variant_param_names(variant)]
    rng = np.random.default_rng(seed)
    out = [w0.copy()]
    for _ in range(n):
        w = w0.copy()
        w[active] += scales(w0)[active] * rel * rng.standard_normal(len(active))
        out.append(w)
    return out


def add_change_arguments(ap, rel: float) -> None:
    """The options of a draw of changed gaits (:func:`changed_sets`) on an argparse parser:
    ``--rel`` (default ``rel``), ``--n`` (16) and ``--seed`` (11)."""
    ap.add_argument("--rel", type=float, default=rel, help="step, in search-space units")
    ap.add_argument("--n", type=int, default=16, help="changed gaits per folder")
    ap.add_argument("--seed", type=int, default=11)
