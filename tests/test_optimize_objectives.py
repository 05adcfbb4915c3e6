"""exogait optimize with objective files, evaluation conditions and --set."""

from __future__ import annotations

import csv
import json

import pytest

from exogait.errors import ExogaitError
from exogait.optimize.cli_support import run_optimize

KW = dict(scenario_name="flat-1.0", init_file="flat-1.0", model_file=None, popsize=4,
          sigma=0.02, max_generations=2, seed=5, start_step=2, duration=0.3, mode="fast",
          quiet=True, workers=1, executor=None, scheduler=None, resume_dir=None)


def history(d):
    with (d / "history.csv").open() as f:
        return list(csv.DictReader(f))


def test_paper_objective_file_reproduces_the_paper_formula(tmp_path):
    run_optimize(out_dir=tmp_path / "legacy", objective=None, **KW)
    run_optimize(out_dir=tmp_path / "file", objective="paper", **KW)
    a = (tmp_path / "legacy" / "history.csv").read_bytes()
    b = (tmp_path / "file" / "history.csv").read_bytes()
    assert a == b  # same columns, bitwise the same values
    assert (tmp_path / "file" / "objective.toml").read_text().startswith("# The paper's")


def test_human_objective_records_terms_and_conditions(tmp_path):
    out = tmp_path / "h"
    run_optimize(out_dir=out, objective="human", set_items=("controller.delays=true",), **KW)
    rows = history(out)
    assert len(rows) == 2
    for col in ("J_trunk", "J_hip", "J_effort", "J_saturation", "J2_nominal", "J2_up3",
                "J2_down3"):
        assert col in rows[0], col
    j2 = [float(rows[0][c]) for c in ("J2_nominal", "J2_up3", "J2_down3")]
    assert float(rows[0]["best_J2"]) == pytest.approx(sum(j2) / 3, rel=1e-9)  # 10 digits
    cfg = json.loads((out / "config.json").read_text())["config"]
    assert cfg["overrides"] == {"controller.delays": True}
    summary = json.loads((out / "best" / "summary.json").read_text())
    assert summary["neural_delays_s"] == [0.02, 0.01, 0.005]
    assert "delays = true" in (out / "best" / "scenario.toml").read_text()


def test_two_workers_give_the_same_run(tmp_path):
    one = tmp_path / "one"
    two = tmp_path / "two"
    run_optimize(out_dir=one, objective="human", **KW)
    run_optimize(out_dir=two, objective="human", **{**KW, "workers": 2})
    assert (one / "history.csv").read_bytes() == (two / "history.csv").read_bytes()
    assert (one / "best.params").read_bytes() == (two / "best.params").read_bytes()


@pytest.mark.parametrize("kw,match", [
    ({"objective": "humane"}, "unknown objective 'humane'"),
    ({"objective": "human", "weight": ("efort=1",)}, "did you mean 'effort'"),
    ({"objective": None, "weight": ("trunk=1",)}, "expected NAME one of"),
    ({"objective": "human", "set_items": ("controller.delay=true",)}, "controller.delay"),
])
def test_bad_options_are_one_line(tmp_path, kw, match):
    with pytest.raises(ExogaitError, match=match) as e:
        run_optimize(out_dir=tmp_path / "x", **{**KW, **kw})
    assert "\n" not in str(e.value)
    assert not (tmp_path / "x").exists()


NOISY = """name = "noisy"
[[term]]
name = "effort"
type = "effort"
weight = 1.0
[[term]]
name = "vel"
type = "speed"
weight = 100.0
[[condition]]
name = "noise"
{reseed}
set = {{ noise = {{ excitation_sd = 0.05, seed = {seed} }} }}
"""


def _job(text, generation=None):
    from exogait.model.loader import default_model_path
    from exogait.scenario import load_scenario
    from exogait.simulation import load_params

    scen = load_scenario("flat-1.0")
    w, _ = load_params("flat-1.0", scen)
    job = {"model": str(default_model_path()), "scenario": scen.source, "params": w.tolist(),
           "duration": 0.3, "mode": "fast", "weights": None, "overrides": None,
           "objective_text": text, "objective_source": "noisy.toml", "step": 2}
    if generation is not None:
        job["generation"] = generation
    return job


def test_reseeded_noise_is_the_seed_plus_the_generation():
    from exogait.optimize.executors import evaluate_job

    fresh = NOISY.format(reseed="reseed = true", seed=3)
    g1 = evaluate_job(_job(fresh, 1))["J2"]
    assert evaluate_job(_job(fresh, 1))["J2"] == g1  # the same generation: the same draws
    assert evaluate_job(_job(fresh, 2))["J2"] != g1
    frozen = NOISY.format(reseed="", seed=4)  # what generation 1 of seed 3 draws
    assert evaluate_job(_job(frozen, 1))["J2"] == g1
    assert evaluate_job(_job(frozen, 2))["J2"] == g1  # no reseed: the generation is ignored
    assert evaluate_job(_job(fresh))["J2"] == evaluate_job(_job(NOISY.format(reseed="",
                                                                               seed=3)))["J2"]


def _assert_resumes_as_uninterrupted(tmp_path, objective_text: str) -> None:
    """Three generations in one go and two then resumed to three give the same history."""
    obj = tmp_path / "objective.toml"
    obj.write_text(objective_text)
    whole, part = tmp_path / "whole", tmp_path / "part"
    run_optimize(out_dir=whole, objective=str(obj), **{**KW, "max_generations": 3})
    run_optimize(out_dir=part, objective=str(obj), **KW)
    run_optimize(out_dir=None, objective=str(obj), **{**KW, "max_generations": 3,
                                                      "resume_dir": part})
    assert (whole / "history.csv").read_bytes() == (part / "history.csv").read_bytes()


def test_a_reseeded_run_resumes_to_the_same_result(tmp_path):
    _assert_resumes_as_uninterrupted(tmp_path, NOISY.format(reseed="reseed = true", seed=3))


class _Recording:
    """An executor that records the jobs of each generation and scores them by their first
    parameter, so the optimiser can be driven without simulating."""

    def __init__(self):
        self.generations: list[list[int]] = []

    def map(self, jobs):
        self.generations.append([j["generation"] for j in jobs])
        return [{"J1": -1.0, "J2": float(j["params"][0]) ** 2, "fell": False,
                 "distance_m": 10.0} for j in jobs]


@pytest.mark.parametrize("reseed", [True, False])
def test_jobs_carry_the_generation_and_reseeded_runs_are_not_elitist(tmp_path, reseed):
    from exogait.optimize.cli_support import _new_config
    from exogait.optimize.runner import Optimizer

    obj = tmp_path / "noisy.toml"
    obj.write_text(NOISY.format(reseed="reseed = true" if reseed else "", seed=3))
    cfg = _new_config("flat-1.0", "flat-1.0", None, popsize=4, sigma=0.02, max_generations=3,
                      seed=5, start_step=2, duration=0.3, mode="fast", workers=1,
                      executor=None, scheduler=None, weight=(), worker_timeout=None,
                      objective=str(obj), set_items=(), restarts=None)
    ex = _Recording()
    opt = Optimizer(cfg, tmp_path / "run", ex)
    assert opt.es.opts["CMA_elitist"] is (not reseed)  # D55; elitist otherwise, as shipped
    for _ in range(3):
        opt.generation()
    assert ex.generations == [[1] * 4, [2] * 4, [3] * 4]  # the generation being evaluated


PUSHED = """name = "pushed"
[[term]]
name = "vel"
type = "speed"
weight = 100.0
[[condition]]
name = "push"
{window}
set = {{ perturbation = [{{ time = {time}, duration = 0.1, force = -400.0 }}] }}
"""


def test_a_push_window_scores_each_generation_with_its_own_push_instant():
    """A job of generation g is scored as the same condition with the push written at
    push_start(g) (D72); the same generation twice, the same score; without a generation,
    the push as written."""
    from exogait.optimize.executors import evaluate_job
    from exogait.optimize.objectives import push_start

    moving = PUSHED.format(window="push_window = [0.05, 0.2]", time=0.1)
    for g in (1, 2):
        fixed = PUSHED.format(window="", time=repr(push_start((0.05, 0.2), g)))
        assert evaluate_job(_job(moving, g))["J2"] == evaluate_job(_job(fixed))["J2"]
    assert evaluate_job(_job(moving, 1))["J2"] != evaluate_job(_job(moving, 2))["J2"]
    assert evaluate_job(_job(moving))["J2"] == evaluate_job(
        _job(PUSHED.format(window="", time=0.1)))["J2"]


def test_a_run_with_a_push_window_is_not_elitist(tmp_path):
    from exogait.optimize.cli_support import _new_config
    from exogait.optimize.runner import Optimizer

    obj = tmp_path / "pushed.toml"
    obj.write_text(PUSHED.format(window="push_window = [0.05, 0.2]", time=0.1))
    cfg = _new_config("flat-1.0", "flat-1.0", None, popsize=4, sigma=0.02, max_generations=3,
                      seed=5, start_step=2, duration=0.3, mode="fast", workers=1,
                      executor=None, scheduler=None, weight=(), worker_timeout=None,
                      objective=str(obj), set_items=(), restarts=None)
    assert Optimizer(cfg, tmp_path / "run", _Recording()).es.opts["CMA_elitist"] is False


def test_a_run_with_a_push_window_resumes_to_the_same_result(tmp_path):
    """Each generation's push instant follows from the generation alone, so a run stopped
    after two generations and resumed scores the third as an uninterrupted run does (D72)."""
    _assert_resumes_as_uninterrupted(tmp_path, PUSHED.format(
        window="push_window = [0.05, 0.2]", time=0.1))
