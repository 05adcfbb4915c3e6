"""``exogait optimize``: configuration, executor, live display, Ctrl-C, final outputs."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import click

from exogait.errors import ExogaitError, Interrupted
from exogait.optimize.runner import OptimizeConfig, Optimizer, write_config

DEFAULTS = {"popsize": 13, "sigma": 0.01, "max_generations": 100, "seed": 1, "start_step": 1,
            "mode": "fast", "executor": "local", "worker_timeout": 300.0, "restarts": 0}


def make_executor(cfg: OptimizeConfig):
    from exogait.optimize.executors import DaskExecutor, LocalExecutor

    if cfg.executor == "dask":
        return DaskExecutor(cfg.scheduler, worker_timeout=cfg.worker_timeout)
    return LocalExecutor(cfg.workers or None)


def _new_config(scenario_name: str | None, init_file: str | None, model_file: str | None,
                **kw: Any) -> OptimizeConfig:
    from exogait.control.reflex import params_to_array
    from exogait.io.params import read_params
    from exogait.model.loader import default_model_path, load_model
    from exogait.optimize.objectives import (
        check_push_windows,
        load_objective,
        objective_path,
        with_weights,
    )
    from exogait.scenario import load_scenario, parse_set_options, resolve_params_path

    if scenario_name is None:
        raise ExogaitError("--scenario is required (or --resume DIR)")
    overrides = parse_set_options(kw.pop("set_items", None) or ())
    scen = load_scenario(scenario_name, overrides)
    model_path = str(Path(model_file).resolve()) if model_file else str(default_model_path())
    load_model(model_path)  # validate once here: a bad file is a user error, not a worker crash
    src = resolve_params_path(init_file) if init_file else resolve_params_path(
        scen.params_source)
    w0 = params_to_array(read_params(src))
    from exogait.optimize.objective import WEIGHTS

    objective = kw.pop("objective", None)
    items = list(kw.pop("weight", None) or ())
    parsed: dict[str, float] = {}
    for item in items:
        name, sep, val = item.partition("=")
        try:
            v = float(val)
        except ValueError:
            v = float("nan")
        if not sep or not (v >= 0 and v < float("inf")):
            raise ExogaitError(f"--weight {item!r}: expected NAME=VALUE with a finite VALUE "
                               f">= 0")
        parsed[name] = v
    obj_text = obj_src = None
    if objective is None:  # the paper's J2, computed as the first version did
        weights = dict(WEIGHTS)
        for name, v in parsed.items():
            if name not in WEIGHTS:
                raise ExogaitError(f"--weight {name}={v}: expected NAME one of "
                                   f"{', '.join(WEIGHTS)} (or give --objective)")
            weights[name] = v
    else:
        obj = load_objective(objective)
        with_weights(obj, parsed)  # validates the names
        weights = parsed or None
        obj_text, obj_src = obj.text, str(objective_path(objective))
    vals = {k: (kw[k] if kw.get(k) is not None else DEFAULTS.get(k)) for k in kw}
    if objective is not None:
        check_push_windows(obj, scen.duration if vals.get("duration") is None
                           else float(vals["duration"]))
    return OptimizeConfig(scenario=str(Path(scen.source).resolve()), model=model_path,
                          init_params=w0.tolist(), init_source=str(src), weights=weights,
                          objective=obj_src, objective_text=obj_text,
                          overrides=overrides or None, variant=scen.reflex_variant, **vals)


def run_optimize(*, scenario_name, init_file, model_file, out_dir, workers, popsize, sigma,
                 max_generations, seed, start_step, duration, mode, executor, scheduler,
                 resume_dir, quiet, weight=(), force=False, worker_timeout=None,
                 objective="human", set_items=(), restarts=None) -> None:
    """``exogait optimize``: a new run in ``out_dir`` or ``--resume resume_dir``.

    The run folder is created complete (config, generation-0 checkpoint, marker) in a hidden
    sibling and moved into place, after the executor is up (a scheduler that cannot be
    reached leaves nothing behind). A lock beside the folder refuses a second writer.
    SIGINT / SIGTERM end the run at once with the last complete generation's checkpoint
    (exit status 130 / 143).
    """
    from exogait.interrupts import install
    from exogait.io.outdir import OutLock, check_out, cleanup, commit_dir, make_tmp, write_marker

    install()
    if worker_timeout is not None and not (0 < worker_timeout <= 86400):
        raise ExogaitError(f"--worker-timeout: must be in (0, 86400] s, got {worker_timeout}")
    if resume_dir is not None:
        out = Path(resume_dir)
        if not out.is_dir():
            raise ExogaitError(f"{out}: no such run folder to resume")
        lock = OutLock(out)
        lock.__enter__()
        try:
            overrides = {"max_generations": max_generations, "workers": workers,
                         "executor": executor, "scheduler": scheduler,
                         "worker_timeout": worker_timeout}
            opt = Optimizer.resume(out, make_executor, overrides)
        except BaseException:
            lock.__exit__(None, None, None)
            raise
    else:
        if out_dir is None:
            raise ExogaitError("--out DIR is required for a new run")
        out = check_out(out_dir, "optimize", force, replace_same=False)
        cfg = _new_config(scenario_name, init_file, model_file, popsize=popsize, sigma=sigma,
                          max_generations=max_generations, seed=seed, start_step=start_step,
                          duration=duration, mode=mode, workers=workers or 0,
                          executor=executor, scheduler=scheduler, weight=weight,
                          worker_timeout=worker_timeout, objective=objective,
                          set_items=set_items, restarts=restarts)
        lock = OutLock(out)
        lock.__enter__()
        try:
            # again under the lock: a run that started and finished meanwhile is not replaced
            check_out(out_dir, "optimize", force, replace_same=False)
            cleanup(out)
            ex = make_executor(cfg)  # before any file: a dead scheduler leaves nothing
            try:
                opt = Optimizer(cfg, out, ex)
                tmp = make_tmp(out)
                try:
                    write_config(tmp, cfg)
                    if cfg.objective_text is not None:  # the objective as run, with the run
                        (tmp / "objective.toml").write_text(cfg.objective_text)
                    opt.commit(tmp)  # generation 0: resumable from the first instant
                    write_marker(tmp, "optimize")
                    commit_dir(tmp, out)
                except BaseException:
                    import shutil

                    shutil.rmtree(tmp, ignore_errors=True)
                    raise
            except BaseException:
                ex.close(kill=True)
                raise
        except BaseException:
            lock.__exit__(None, None, None)
            raise
    try:
        if not quiet:
            from exogait.cli import compile_notice

            compile_notice()
        try:
            state = _run_with_display(opt, quiet)
        except (Interrupted, KeyboardInterrupt) as e:
            opt.executor.close(kill=True)
            click.echo(f"interrupted: {out}/checkpoint.pkl holds generation "
                       f"{len(opt.state.history)}; continue with exogait optimize --resume "
                       f"{out}", err=True)
            raise e if isinstance(e, Interrupted) else Interrupted(2) from None
        except BaseException:
            opt.executor.close(kill=True)
            raise
        opt.executor.close()
        _finish(opt, out, quiet)
    finally:
        lock.__exit__(None, None, None)
    if not quiet:
        click.echo(f"{state.stop_reason}; {state.generation} generations, "
                   f"{state.evaluations} evaluations, {state.wall_time_s:.0f} s; step "
                   f"{state.step}, best J = {state.best_J:.6g}")


def _run_with_display(opt: Optimizer, quiet: bool):
    if quiet:
        return opt.run()
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    t0 = time.perf_counter()
    evals0 = opt.state.evaluations
    with Progress(TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn(),
                  console=Console(stderr=True), transient=False) as bar:
        task = bar.add_task("starting", total=opt.cfg.max_generations,
                            completed=opt.state.generation)

        def show(row: dict[str, Any], o: Optimizer) -> None:
            rate = (o.state.evaluations - evals0) / max(time.perf_counter() - t0, 1e-9)
            bar.update(task, completed=row["generation"],
                       description=f"gen {row['generation']} step {row['step']} "
                                   f"best J {row['best_J']:.4g} {rate:.1f} evals/s")

        return opt.run(progress=show)


def _finish(opt: Optimizer, out: Path, quiet: bool) -> None:
    from exogait.io.params import write_params
    from exogait.io.results import write_results
    from exogait.model.loader import load_model
    from exogait.scenario import load_scenario
    from exogait.simulation import simulate

    best = opt.best_params()
    write_params(out / "best.params", best,
                 header=f"Best parameters of exogait optimize (step {opt.state.step}, "
                        f"J = {opt.state.best_J:.6g}, generation {opt.state.generation}).")
    model = load_model(opt.cfg.model)
    from exogait.optimize.runner import run_overrides

    scen = load_scenario(opt.cfg.scenario, run_overrides(opt.cfg))
    import numpy as np

    from exogait.cli import scenario_text

    res = simulate(model, scen, np.array(list(best.values())), duration=opt.cfg.duration,
                   mode=opt.cfg.mode, params_source=str(out / "best.params"))
    res.summary.pop("wall_time_s", None)
    write_results(out / "best", res, scenario_text=scenario_text(scen, opt.cfg.overrides or {}),
                  model_text=Path(opt.cfg.model).read_text(), force=True)
    if not quiet:
        s = res.summary
        flag = "FAILED: " if s.get("failed") else ("FELL: " if s.get("fell") else "")
        click.echo(f"best: {flag}{s['stop_reason']} after {s['simulated_time_s']:.2f} s, "
                   f"{_fmt(s['distance_m'], 2)} m, {_fmt(s['mean_speed_m_s'], 3)} m/s -> "
                   f"{out / 'best.params'}, {out / 'best'}/")


def _fmt(v, digits: int) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"
