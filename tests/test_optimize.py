"""The CMA-ES optimiser: outputs, kill and resume, executors agree, failure penalties."""

from __future__ import annotations

import csv
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from exogait.optimize.objective import FAIL_PENALTY, PSI_M, WEIGHTS, evaluate_summary

EXE = [sys.executable, "-m", "exogait.cli", "optimize"]
COMMON = ["--scenario", "flat-1.0", "--duration", "0.6", "--popsize", "4", "--seed", "3",
          "--sigma", "0.05", "--quiet"]


def history(d: Path) -> list[dict[str, str]]:
    with (d / "history.csv").open() as f:
        return list(csv.DictReader(f))


def j_columns(rows):
    return [(r["generation"], r["step"], r["best_J"], r["median_J"], r["sigma"]) for r in rows]


def test_objective_terms_closed_form():
    summary = {"stop_reason": "completed", "fell": False, "simulated_time_s": 10.0}
    sums = {"steps": 2000, "vel_sq_sum": 2000 * 0.01, "ankle_excess_sum_rad": 2000 * 0.002,
            "grf_excess_sum_bw": 2000 * 0.003, "metabolic_energy_J": 3000.0,
            "x_com_start_m": -0.1, "x_com_end_m": 9.9}
    ev = evaluate_summary(summary, sums, slope=np.arctan(0.1), target_speed=1.0,
                          total_mass=75.0)
    assert ev.J1 == pytest.approx(PSI_M - np.sqrt(1.01) * 10.0)
    assert ev.J_vel == pytest.approx(0.01)
    assert ev.J_angle == pytest.approx(0.002)
    assert ev.J_grf == pytest.approx(0.003)
    assert ev.J_effort == pytest.approx(3000.0 / (75.0 * 10.0))
    assert ev.J_knee == 0.0
    assert ev.J2 == pytest.approx(WEIGHTS["vel"] * 0.01 + WEIGHTS["angle"] * 0.002
                                  + WEIGHTS["grf"] * 0.003 + WEIGHTS["effort"] * 4.0)
    fell = evaluate_summary(dict(summary, fell=True), sums, 0.0, 1.0, 75.0)
    assert fell.J_vel == pytest.approx(1.01)  # delta_vel = 1 on a fall
    bad = evaluate_summary(dict(summary, stop_reason="non-finite state (q[x_UB])"), sums, 0.0,
                           1.0, 75.0)
    assert bad.failed and bad.J1 == FAIL_PENALTY and bad.J2 == FAIL_PENALTY


def test_two_generations_then_resume_to_three(tmp_path):
    d = tmp_path / "run"
    r = subprocess.run([*EXE, *COMMON, "--max-generations", "2", "--workers", "2", "--out",
                        str(d)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert [int(x["generation"]) for x in history(d)] == [1, 2]
    assert (d / "checkpoint.pkl").exists() and (d / "best.params").exists()
    assert (d / "best" / "summary.json").exists() and (d / "config.json").exists()
    r = subprocess.run([*EXE, "--resume", str(d), "--max-generations", "3", "--quiet"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert [int(x["generation"]) for x in history(d)] == [1, 2, 3]


def test_killed_run_resumes_to_the_same_result(tmp_path):
    # Many short generations, so that the kill lands mid-run even on a fast machine (a 4-generation
    # run once finished inside one polling interval on CI).
    n_gen = 40
    ref = tmp_path / "ref"
    r = subprocess.run([*EXE, *COMMON, "--max-generations", str(n_gen), "--workers", "1", "--out",
                        str(ref)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert len(history(ref)) == n_gen
    killed = tmp_path / "killed"
    p = subprocess.Popen([*EXE, *COMMON, "--max-generations", str(n_gen), "--workers", "1", "--out",
                          str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while time.time() - t0 < 300 and p.poll() is None:
        if (killed / "history.csv").exists() and len(history(killed)) >= 2:
            break
        time.sleep(0.01)
    p.send_signal(signal.SIGKILL)
    p.wait()
    n_before = len(history(killed))
    assert 2 <= n_before < n_gen, "the kill must land mid-way for this test to mean anything"
    r = subprocess.run([*EXE, "--resume", str(killed), "--quiet"], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert j_columns(history(killed)) == j_columns(history(ref))
    assert (killed / "best.params").read_text() == (ref / "best.params").read_text()


def test_dask_matches_local_pool(tmp_path):
    distributed = pytest.importorskip("distributed")
    from exogait.optimize.cli_support import run_optimize

    kw = dict(scenario_name="flat-1.0", init_file=None, model_file=None, popsize=4, sigma=0.05,
              max_generations=2, seed=5, start_step=1, duration=0.4, mode="fast",
              resume_dir=None, quiet=True)
    local = tmp_path / "local"
    run_optimize(out_dir=str(local), workers=2, executor="local", scheduler=None, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask_dir = tmp_path / "dask"
        run_optimize(out_dir=str(dask_dir), workers=None, executor="dask",
                     scheduler=cluster.scheduler_address, **kw)
    assert j_columns(history(dask_dir)) == j_columns(history(local))
    assert (dask_dir / "best.params").read_text() == (local / "best.params").read_text()


def _dying_job(job):
    """Worker function for the test below: kills its worker process once, then evaluates."""
    import os

    from exogait.optimize import executors

    for j in job:
        marker = j.get("die_marker")
        if marker and not os.path.exists(marker):
            with open(marker, "w") as f:
                f.write("died")
            os._exit(1)
    return executors._real_evaluate_chunk([{k: v for k, v in j.items() if k != "die_marker"}
                                           for j in job])


def test_a_worker_lost_mid_generation_does_not_lose_it(tmp_path, monkeypatch):
    from exogait.model.loader import default_model_path
    from exogait.optimize import executors
    from exogait.scenario import load_scenario
    from exogait.simulation import load_params

    scen = load_scenario("flat-1.0")
    w, _ = load_params(None, scen)
    jobs = [{"model": str(default_model_path()), "scenario": scen.source,
             "params": (w * (1 + 0.01 * k)).tolist(), "duration": 0.3, "mode": "fast",
             "weights": None} for k in range(4)]
    expected = executors.LocalExecutor(1).map(jobs)
    monkeypatch.setattr(executors, "_real_evaluate_chunk", executors.evaluate_chunk,
                        raising=False)
    monkeypatch.setattr(executors, "evaluate_chunk", _dying_job)
    marker = tmp_path / "died"
    jobs[2] = dict(jobs[2], die_marker=str(marker))
    ex = executors.LocalExecutor(2)
    try:
        got = ex.map(jobs)
    finally:
        ex.close()
    assert marker.exists(), "the worker must really have died"
    assert got == expected


class _FlatJ2:
    """An executor (no simulation) whose J2 is a bowl around a point the start is not at, or
    flat (``flat=True``: every search converges at its first generation, on tolfun)."""

    def __init__(self, w0, flat=False):
        self.w0 = np.asarray(w0)
        self.flat = flat

    def map(self, jobs):
        def j2(w):
            j = 1.0 if self.flat else float(np.sum((w / self.w0 - 1.2) ** 2))
            assert np.isfinite(j), "a zero in w0: the bowl is NaN"  # keeps the tests meaningful
            return j
        return [{"J1": -1.0, "J2": j2(np.asarray(j["params"])), "fell": False} for j in jobs]


def _restart_config(restarts):
    from exogait.control.reflex import INITIAL_PARAMS, params_to_array
    from exogait.optimize.runner import OptimizeConfig

    zero = {n: 0.1 for n, v in INITIAL_PARAMS.items() if v == 0.0}
    w0 = params_to_array({**INITIAL_PARAMS, **zero})  # no zero entries (see _FlatJ2)
    assert np.all(w0 != 0.0)
    # a shipped scenario: the run reads from it whether the posture's offsets are searched
    return OptimizeConfig(scenario="flat-1.0", model="-", init_params=w0.tolist(),
                          init_source="-", start_step=2, popsize=4, sigma=0.05,
                          max_generations=400, seed=7, restarts=restarts, variant="paper"), w0


def test_ipop_restarts_double_the_population_from_the_best_point(tmp_path):
    from exogait.optimize.runner import Optimizer

    cfg, w0 = _restart_config(restarts=2)
    opt = Optimizer(cfg, tmp_path, _FlatJ2(w0))
    sizes, best_at_restart = [], []
    while not opt.state.converged and opt.state.generation < cfg.max_generations:
        before = opt.state.restart
        row = opt.generation()
        sizes.append(opt.state.evaluations)
        assert row["restart"] == before  # the row names the search that made it
        if opt.state.restart != before:
            best_at_restart.append((opt.state.best_J, list(opt.state.best_x)))
            # the new search is centred on the best point so far, with the initial sigma
            assert np.allclose(opt.es.mean, opt.state.best_x)
            assert opt.es.sigma == pytest.approx(cfg.sigma)
    assert opt.state.converged and opt.state.restart == 2, opt.state.stop_reason
    assert opt.es.popsize == 16 and len(best_at_restart) == 2
    per_gen = np.diff([0, *sizes])
    assert set(per_gen) == {4, 8, 16}  # 4, then doubled at each restart
    # restarts never lose the best point: best J only falls
    assert best_at_restart[1][0] <= best_at_restart[0][0]
    assert "restart" in cfg.history_fields()


def test_no_restarts_by_default_stops_at_the_first_convergence(tmp_path):
    from exogait.optimize.runner import Optimizer

    for restarts in (0, 3):
        cfg, w0 = _restart_config(restarts=restarts)
        opt = Optimizer(cfg, tmp_path, _FlatJ2(w0, flat=True))
        opt.run()
        assert opt.state.converged and opt.state.restart == restarts
        # one generation per search: 4, then 8, 16, 32 with restarts
        assert opt.state.generation == restarts + 1
        assert opt.state.evaluations == sum(4 * 2 ** k for k in range(restarts + 1))
    cfg, _ = _restart_config(restarts=0)
    assert "restart" not in cfg.history_fields()


def test_a_resumed_run_restarts_as_an_uninterrupted_one(tmp_path):
    from exogait.optimize.runner import Optimizer

    cfg, w0 = _restart_config(restarts=1)
    ref = Optimizer(cfg, tmp_path / "ref", _FlatJ2(w0))
    (tmp_path / "ref").mkdir()
    ref.run()
    (tmp_path / "cut").mkdir()
    cut = Optimizer(cfg, tmp_path / "cut", _FlatJ2(w0))
    while cut.state.restart == 0:  # stop just after the restart
        cut.state.history.append(cut.generation())
        cut.state.wall_times.append(0.0)
    cut.commit()
    again = Optimizer.resume(tmp_path / "cut", lambda c: _FlatJ2(w0), {})
    again.run()
    assert again.state.best_J == ref.state.best_J and again.state.best_x == ref.state.best_x
    assert again.state.generation == ref.state.generation


def test_a_variant_searches_only_the_parameters_it_reads(tmp_path):
    # gh2010_placement: CMA-ES moves its 29 parameters; the 11 its laws do not read keep w0
    from exogait.control import reflex as rf
    from exogait.optimize import space
    from exogait.optimize.runner import Optimizer

    cfg, w0 = _restart_config(restarts=0)
    w0 = rf.complete_params(w0)
    cfg.init_params, cfg.variant = w0.tolist(), "gh2010_placement"
    opt = Optimizer(cfg, tmp_path, _FlatJ2(w0))
    active = space.active_indices("gh2010_placement")
    assert len(active) == 29 and opt.es.N == 29
    assert [rf.PARAM_NAMES[i] for i in active] == list(rf.variant_param_names("gh2010_placement"))
    for _ in range(3):
        opt.generation()
    w = np.array(list(opt.best_params().values()))
    idle = [i for i in range(rf.N_PARAMS) if i not in set(active)]
    assert np.array_equal(w[idle], w0[idle]) and not np.array_equal(w[active], w0[active])
    # the other variants search the paper's 29, in order
    assert list(space.active_indices("gh2010")) == list(range(29))
    # bounds follow the active parameters
    lo, hi = space.normalised_bounds(w0, active)
    assert len(lo) == len(hi) == 29


def test_a_scenario_that_searches_the_initial_offsets_adds_them_to_the_search(tmp_path):
    # D71: search_initial_offsets = true (here by --set, as a run's overrides) adds the 7
    # offsets of the initial posture to the variant's search, each on a 0.5 rad scale
    from exogait.control import reflex as rf
    from exogait.optimize import space
    from exogait.optimize.runner import Optimizer

    cfg, w0 = _restart_config(restarts=0)  # every zero of the table at 0.1 (see _FlatJ2)
    w0 = rf.complete_params(w0)
    offsets = [rf.PARAM_NAMES.index(r[0]) for r in rf.INITIAL_OFFSET_PARAMETERS]
    cfg.init_params, cfg.variant = w0.tolist(), "gh2010_load_balance"
    cfg.overrides = {"search_initial_offsets": True}
    opt = Optimizer(cfg, tmp_path, _FlatJ2(w0))
    own = space.active_indices("gh2010_load_balance")
    assert list(opt.active) == sorted([*own, *offsets]) and opt.es.N == len(own) + 7
    assert np.all(space.scales(w0)[offsets] == space.OFFSET_SCALE_FLOOR)
    for _ in range(3):
        opt.generation()
    w = np.array(list(opt.best_params().values()))
    idle = [i for i in range(rf.N_PARAMS) if i not in set(opt.active)]
    assert np.array_equal(w[idle], w0[idle]) and np.all(w[offsets] != w0[offsets])
    # without the key the same run searches the variant's own parameters only
    cfg.overrides = None
    assert list(Optimizer(cfg, tmp_path / "b", _FlatJ2(w0)).active) == list(own)


def test_a_checkpoint_from_before_the_variant_field_resumes_as_it_ran(tmp_path):
    # human2-flat-1.1-ipop (stopped, kept resumable) was made when flat-1.1 used gh2010 and
    # the config had no variant: it resumes with 29 dimensions and gh2010 pinned, though the
    # scenario file now names another variant (gh2010_load_balance)
    import shutil

    from exogait.control import reflex as rf
    from exogait.optimize.runner import Optimizer, run_overrides

    src = Path(__file__).resolve().parents[1] / "optimizations" / "human2-flat-1.1-ipop"
    run = tmp_path / "run"
    shutil.copytree(src, run)
    opt = Optimizer.resume(run, lambda cfg: _FlatJ2(np.ones(rf.N_PARAMS)), {})
    assert opt.cfg.variant == "gh2010" and opt.es.N == 29 and len(opt.active) == 29
    job = opt.jobs([np.zeros(29)])[0]
    assert run_overrides(opt.cfg)["controller.variant"] == "gh2010"
    assert job["overrides"]["controller.variant"] == "gh2010"
    assert len(job["params"]) == len(opt.best_params()) == rf.N_PARAMS


def test_a_checkpoint_from_before_the_variant_field_resumes_with_the_variant_it_set(tmp_path):
    # human4-flat-1.0 (kept resumable) ran gh2010_placement through
    # --set controller.variant before the config had a variant: that one it resumes with,
    # searching its 29 (20 of the paper's and its own 9), not gh2010's
    import shutil

    from exogait.control import reflex as rf
    from exogait.optimize import space
    from exogait.optimize.runner import Optimizer, run_overrides

    src = Path(__file__).resolve().parents[1] / "optimizations" / "human4-flat-1.0"
    run = tmp_path / "run"
    shutil.copytree(src, run)
    opt = Optimizer.resume(run, lambda cfg: _FlatJ2(np.ones(rf.N_PARAMS)), {})
    assert opt.cfg.variant == "gh2010_placement" and opt.es.N == 29
    assert list(opt.active) == list(space.active_indices("gh2010_placement"))
    assert run_overrides(opt.cfg)["controller.variant"] == "gh2010_placement"


def test_an_unknown_variant_in_an_old_checkpoint_config_is_a_one_line_error():
    from exogait.errors import ExogaitError
    from exogait.optimize.runner import _active

    cfg, _ = _restart_config(restarts=0)
    cfg.variant, cfg.overrides = None, {"controller.variant": "nope"}
    with pytest.raises(ExogaitError, match="controller.variant = 'nope' is not one of paper"):
        _active(cfg)
