"""Command-line interface: ``exogait simulate | scenarios | bench``.

User mistakes (bad files, keys, values, paths) print one line and exit with status 2.
"""

from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import click

from exogait import __version__
from exogait.errors import ExogaitError


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the CLI; errors become one line on stderr and a documented status.

    2: user error; 3: environment failure (disk full, lost Dask scheduler or workers); 130 /
    143: SIGINT / SIGTERM (see ``docs/reliability.md``).
    """
    from exogait.errors import EXIT_ENVIRONMENT, EXIT_SIGINT, Interrupted
    from exogait.interrupts import install

    install()
    try:
        rc = cli.main(args=argv, prog_name="exogait", standalone_mode=False)
    except Interrupted as e:
        click.echo(f"exogait: interrupted ({signal.Signals(e.signum).name})", err=True)
        sys.exit(e.exit_status)
    except ExogaitError as e:
        click.echo(f"exogait: error: {_one_line(str(e))}", err=True)
        sys.exit(e.exit_status)
    except click.UsageError as e:
        click.echo(f"exogait: error: {_one_line(e.format_message())}", err=True)
        sys.exit(2)
    except click.Abort:
        click.echo("exogait: aborted", err=True)
        sys.exit(EXIT_SIGINT)
    except OSError as e:
        # the machine let the run down (disk full, a raced rename, ...): one line, status 3
        click.echo(f"exogait: error: {_one_line(os_message(e))}", err=True)
        sys.exit(EXIT_ENVIRONMENT)
    except MemoryError:
        click.echo("exogait: error: out of memory", err=True)
        sys.exit(EXIT_ENVIRONMENT)
    sys.exit(rc if isinstance(rc, int) else 0)


def os_message(e: OSError) -> str:
    """One line for an OSError: the path, what went wrong, and for a full disk, say so."""
    import errno

    what = e.strerror or str(e)
    if e.errno in (errno.ENOSPC, errno.EDQUOT):
        what = f"{what} (disk full; free space and run again, or --resume an optimisation)"
    where = e.filename if e.filename is not None else ""
    if e.filename2 is not None:
        where = f"{where} -> {e.filename2}"
    return f"{where}: {what}" if where else what


def _one_line(msg: str) -> str:
    """Messages are one line by contract; fold any newline a library put in."""
    return " ".join(msg.split("\n")).strip()


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="exogait")
def cli() -> None:
    """Predictive simulation of a human walking with a hip exoskeleton."""


_FORCE = click.option("--force", is_flag=True,
                      help="Replace --out even if it is not a result folder of this command.")


@cli.command()
@click.option("--scenario", "scenario_name", default="flat-1.0", show_default=True,
              help="A shipped scenario name (see `exogait scenarios`) or a .toml file.")
@click.option("--params", "params_file", default=None,
              help="Reflex parameter file (name = value); default: the scenario's.")
@click.option("--model", "model_file", default=None, type=click.Path(dir_okay=False),
              help="Model file (TOML); default: the shipped H0914 + exoskeleton model.")
@click.option("--duration", type=float, default=None,
              help="Simulated time in s, up to 600 (default: the scenario's, 10).")
@click.option("--mode", type=click.Choice(["fast", "paper"]), default="fast", show_default=True,
              help="fast: semi-implicit 1 ms; paper: RK4 0.5 ms (docs/decisions.md D22).")
@click.option("--out", "out_dir", required=True,
              help="Results folder: new, empty, or an earlier `simulate` result (replaced "
                   "atomically).")
@click.option("--set", "set_items", multiple=True, metavar="KEY=VALUE",
              help="Override a scenario value by dotted key, e.g. exoskeleton.peak_force=100 "
                   "(VALUE as in TOML); repeatable.")
@_FORCE
@click.option("--quiet", is_flag=True, help="No progress display or summary.")
def simulate(scenario_name: str, params_file: str | None, model_file: str | None,
             duration: float | None, mode: str, out_dir: str, force: bool, quiet: bool,
             set_items: tuple[str, ...]) -> None:
    """Simulate a scenario and write summary.json and timeseries.csv to --out."""
    from exogait.io.outdir import OutLock
    from exogait.io.results import check_output_dir, write_results
    from exogait.model.loader import default_model_path, load_model
    from exogait.scenario import MAX_DURATION_S, load_scenario, parse_set_options
    from exogait.simulation import load_params
    from exogait.simulation import simulate as run_sim

    if duration is not None and not (duration > 0 and duration <= MAX_DURATION_S):
        raise ExogaitError(f"--duration: must be a number of seconds in (0, {MAX_DURATION_S:g}]"
                           f", got {duration}")
    out = check_output_dir(out_dir, "simulate", force)
    model = load_model(model_file)
    overrides = parse_set_options(set_items)
    scenario = load_scenario(scenario_name, overrides)
    params, psrc = load_params(params_file, scenario)
    dur = scenario.duration if duration is None else duration
    scen_text = scenario_text(scenario, overrides)
    model_text = Path(model_file or default_model_path()).read_text()
    with OutLock(out):  # a second writer of --out is refused from here until the end
        if not quiet:
            compile_notice()
        if quiet or dur < 3.0:
            result = run_sim(model, scenario, params, duration=dur, mode=mode,
                             params_source=psrc)
        else:
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            with Progress(TextColumn("simulating {task.description}"), BarColumn(),
                          TextColumn("{task.completed:.2f}/{task.total:.1f} s"),
                          TimeRemainingColumn(), transient=True,
                          console=_stderr_console()) as bar:
                task = bar.add_task(scenario.name, total=dur)
                result = run_sim(model, scenario, params, duration=dur, mode=mode,
                                 params_source=psrc,
                                 progress=lambda t, _d: bar.update(task, completed=t))
        wall = result.summary.pop("wall_time_s")
        files = {}
        if scenario.exo.python is not None:
            from exogait.control.exo import controller_source

            src = controller_source(scenario.exo.python)
            if src is not None:
                files[f"controller_{src[0]}"] = src[1]
        target = write_results(out, result, scenario_text=scen_text, model_text=model_text,
                               force=force, files=files)
    if not quiet:
        s = result.summary
        cot = s["cost_of_transport_J_per_kg_m"]
        coth = s.get("cost_of_transport_human_J_per_kg_m")
        flag = "FAILED: " if s.get("failed") else ("FELL: " if s["fell"] else "")
        click.echo(f"{flag}{scenario.name} ({mode}): {s['stop_reason']} after "
                   f"{s['simulated_time_s']:.3f} s; distance {_num(s['distance_m'])} m, "
                   f"mean speed {_num(s['mean_speed_m_s'])} m/s, metabolic energy "
                   f"{_num(s['metabolic_energy_J'], 1)} J"
                   + (f", CoT {cot:.2f} J/(kg m)" if cot is not None else "")
                   + (f" ({coth:.2f} per kg of the human)" if coth is not None else "")
                   + f"; {s['simulated_time_s'] / max(wall, 1e-9):.0f}x real time")
        if s.get("gait_valid", True):
            _echo_gait(result, model.total_mass)
        else:
            click.echo("gait metrics withheld: the run "
                       + ("failed" if s.get("failed") else "fell"))
        click.echo(f"results: {target}/summary.json, timeseries.csv")


def scenario_text(scenario, overrides: dict) -> str:
    """The scenario as run: the file's text, or with --set overrides the effective table."""
    if not overrides:
        return Path(scenario.source).read_text(encoding="utf-8")
    import tomli_w

    head = "".join(f"# --set {k}={v!r}\n" for k, v in overrides.items())
    return f"# {scenario.source} with overrides\n{head}" + tomli_w.dumps(scenario.raw)


def _num(v, digits: int = 3) -> str:
    return "n/a" if v is None else f"{v:.{digits}f}"


def compile_notice() -> None:
    """Say so when the numba kernels must be compiled (first run, ~20 s), instead of a bar
    that seems frozen (once per process: exogait.core.jit)."""
    from exogait.core.jit import announce_compile

    announce_compile(write=lambda msg: click.echo(msg, err=True))


def _echo_gait(result, total_mass: float) -> None:
    """A few gait metrics, when the run has complete gait cycles."""
    from exogait.analysis.gait import analyse

    table = {c: result.data[:, i] for i, c in enumerate(result.columns)}
    g = analyse(table, total_mass, n_cycles=7)
    if min(g.n_cycles.values()) < 1:
        return
    peaks = ", ".join(f"{m[2:]} {v[0]:.2f}" for m, v in g.peak_activation.items()
                      if m.startswith("r_"))
    click.echo(f"gait (last {g.n_cycles['r']} right cycles): cadence "
               f"{g.cadence_steps_per_min:.1f} steps/min, stride {g.stride_length_m['r']:.2f} m "
               f"in {g.stride_time_s['r']:.2f} s, stance {100 * g.stance_fraction['r']:.0f} %, "
               f"peak interaction torque {g.peak_interaction_torque_Nm['r']:.1f} N m")
    click.echo(f"peak activations (right): {peaks}")


def _stderr_console():
    from rich.console import Console

    return Console(stderr=True)


@cli.command()
def objectives() -> None:
    """List the shipped objective files."""
    from exogait.core.layout import QUANTITY_TABLE
    from exogait.optimize.objectives import list_objectives, load_objective

    for name in list_objectives():
        o = load_objective(name)
        click.echo(f"{name:12s} {o.description} ({len(o.terms)} terms, "
                   f"{len(o.conditions)} condition{'s' if len(o.conditions) > 1 else ''})")
    click.echo("\nquantities of range terms (quantity = NAME; range in the unit shown):")
    for q, unit, _, per_leg, doc in QUANTITY_TABLE:
        click.echo(f"  {q:20s} {unit:6s} {doc}{' (each leg)' if per_leg else ''}")


@cli.command()
def scenarios() -> None:
    """List the shipped scenarios."""
    from exogait.scenario import list_scenarios, load_scenario

    for name in list_scenarios():
        s = load_scenario(name)
        click.echo(f"{name:12s} {s.description}")


@cli.command()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--repeats", type=click.IntRange(1, 100), default=5, show_default=True)
@click.option("--no-opensim", is_flag=True, help="Skip the OpenSim comparison.")
@click.option("--compile-time", is_flag=True,
              help="Also measure the one-time JIT compile cost (fresh process, empty cache).")
@click.option("--opensim-duration", type=click.FloatRange(0.01, 100.0), default=10.0,
              show_default=True, help="Simulated seconds for the OpenSim run.")
def bench(as_json: bool, repeats: int, no_opensim: bool, compile_time: bool,
          opensim_duration: float) -> None:
    """Time the simulation step (and OpenSim on the same model)."""
    from exogait.bench import run_bench

    res = run_bench(repeats, with_opensim=not no_opensim, with_compile=compile_time,
                    opensim_duration=opensim_duration)
    if as_json:
        click.echo(json.dumps(res))
    else:
        for k, v in res.items():
            click.echo(f"{k:28s} {v:.4g}" if isinstance(v, float) else f"{k:28s} {v}")


@cli.command()
@click.option("--scenario", "scenario_name", default=None,
              help="Scenario name or .toml file (required unless --resume).")
@click.option("--init", "init_file", default=None,
              help="Initial parameter file (default: the scenario's parameter set).")
@click.option("--model", "model_file", default=None, type=click.Path(dir_okay=False),
              help="Model file (default: the shipped model).")
@click.option("--out", "out_dir", default=None,
              help="Run directory (history.csv, checkpoint.pkl, best.params, best/).")
@click.option("--workers", type=click.IntRange(1, 4096), default=None,
              help="Local worker processes (default: all cores).")
@click.option("--popsize", type=click.IntRange(2, 10000), default=None,
              help="CMA-ES population (default 13, the paper's).")
@click.option("--sigma", type=click.FloatRange(min=1e-9, min_open=False), default=None,
              help="Initial step size in normalised units (default 0.01, the paper's).")
@click.option("--max-generations", type=click.IntRange(1, 10**7), default=None,
              help="Generation limit (default 100).")
@click.option("--restarts", type=click.IntRange(0, 20), default=None,
              help="IPOP restarts of step 2: when it converges, start again from the best "
                   "point with the initial sigma and twice the population (default 0).")
@click.option("--seed", type=int, default=None, help="Random seed (default 1).")
@click.option("--start-step", type=click.IntRange(1, 2), default=None,
              help="1: J1 then J2 (the paper's protocol); 2: J2 only, from --init.")
@click.option("--duration", type=click.FloatRange(min=0.01, max=600.0), default=None,
              help="Simulated seconds per evaluation (default: the scenario's, 10 s).")
@click.option("--mode", type=click.Choice(["fast", "paper"]), default=None,
              help="Integrator of each evaluation: fast (semi-implicit 1 ms, default) or "
                   "paper (RK4 0.5 ms).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default=None,
              help="Where evaluations run: local (a process pool, default) or dask (an "
                   "existing cluster, --scheduler).")
@click.option("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT.")
@click.option("--worker-timeout", type=float, default=None,
              help="Dask: seconds to wait for a worker (none yet, or all lost) before "
                   "failing with status 3 (default 300).")
@click.option("--resume", "resume_dir", default=None,
              help="Continue the run in this directory from its last checkpoint.")
@click.option("--objective", default="human", show_default=True,
              help="Objective file of step 2 (J2): a shipped name (human, paper; `exogait "
                   "objectives`) or a .toml file. 'paper' is the paper's eqs. (35)-(39).")
@click.option("--weight", multiple=True, metavar="NAME=VALUE",
              help="Override the weight of a term of the objective (e.g. effort=0.2); "
                   "repeatable.")
@click.option("--set", "set_items", multiple=True, metavar="KEY=VALUE",
              help="Override a scenario value by dotted key (as simulate --set); repeatable.")
@click.option("--force", is_flag=True,
              help="Replace --out even if it holds another run or other files.")
@click.option("--quiet", is_flag=True, help="No progress display or summary.")
def optimize(scenario_name, init_file, model_file, out_dir, workers, popsize, sigma,
             max_generations, seed, start_step, duration, mode, executor, scheduler,
             worker_timeout, resume_dir, force, quiet, weight, objective, set_items,
             restarts) -> None:
    """Optimise the reflex parameters its controller variant reads, with the paper's two-step
    CMA-ES.

    Ctrl-C, SIGTERM or a kill keep the last complete generation; --resume DIR continues to
    the same result as an uninterrupted run.
    """
    from exogait.optimize.cli_support import run_optimize

    run_optimize(scenario_name=scenario_name, init_file=init_file, model_file=model_file,
                 out_dir=out_dir, workers=workers, popsize=popsize, sigma=sigma,
                 max_generations=max_generations, seed=seed, start_step=start_step,
                 duration=duration, mode=mode, executor=executor, scheduler=scheduler,
                 resume_dir=resume_dir, quiet=quiet, weight=weight, force=force,
                 worker_timeout=worker_timeout,
                 objective=objective, set_items=set_items, restarts=restarts)


# -- design studies (issue 11): `exogait study`, `exogait studies` ----------------------------
@cli.command()
@click.argument("study_file", required=False)
@click.option("--out", "out_dir", default=None,
              help="Study folder (study.csv, checkpoint.json, points/): new, empty or a "
                   "finished study (replaced).")
@click.option("--workers", type=click.IntRange(1, 4096), default=None,
              help="Local worker processes for the adapted human's optimisations (default: "
                   "all cores).")
@click.option("--executor", type=click.Choice(["local", "dask"]), default=None,
              help="Where the optimisations' evaluations run (as optimize).")
@click.option("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT.")
@click.option("--worker-timeout", type=float, default=None,
              help="Dask: seconds to wait for a worker before failing (default 300).")
@click.option("--generations", type=click.IntRange(1, 10**6), default=None,
              help="CMA-ES generations per adapted point (overrides the file's).")
@click.option("--resume", "resume_dir", default=None,
              help="Continue the study in this folder from its last checkpoint.")
@click.option("--force", is_flag=True, help="Replace --out whatever it holds.")
@click.option("--quiet", is_flag=True, help="No progress lines.")
def study(study_file, out_dir, workers, executor, scheduler, worker_timeout, generations,
          resume_dir, force, quiet) -> None:
    """Run a design study: a grid of device settings with the human fixed, adapted or both,
    or a simulated human-in-the-loop optimisation ([optimize]); see docs/studies.md.

    A checkpoint follows each point; Ctrl-C, SIGTERM or kill -9 keep the finished points and
    --resume DIR continues to the same study.csv as an uninterrupted run.
    """
    from exogait.errors import Interrupted
    from exogait.study.run import run_study

    def show(done: int, total: int, row: dict) -> None:
        if quiet:
            return
        ch = row.get("metabolic_change_percent")
        click.echo(f"point {row['point']} ({row['human']}): "
                   + ("FELL, " if row.get("fell") else "")
                   + (f"metabolic {ch:+.2f} %" if ch is not None else "metabolic n/a")
                   + f" [{done}/{total}]", err=True)

    if not quiet and resume_dir is None:
        compile_notice()
    try:
        out = run_study(study_file, out_dir, workers=workers, executor=executor,
                        scheduler=scheduler, worker_timeout=worker_timeout,
                        generations=generations, resume_dir=resume_dir, force=force,
                        progress=show)
    except (Interrupted, KeyboardInterrupt) as e:
        where = resume_dir or out_dir
        click.echo(f"interrupted: {where}/checkpoint.json holds the finished points; continue "
                   f"with exogait study --resume {where}", err=True)
        raise e if isinstance(e, Interrupted) else Interrupted(2) from None
    if not quiet:
        click.echo(f"study: {out}/study.csv")


@cli.command()
def studies() -> None:
    """List the shipped example studies."""
    from exogait.study.spec import list_studies, load_study

    for name in list_studies():
        s = load_study(name)
        click.echo(f"{name:24s} {s.description}")


def _register_commands() -> None:
    from exogait.analysis.cli_figures import COMMANDS as figure_commands
    from exogait.interop.cli_interop import COMMANDS as interop_commands

    for c in [*figure_commands, *interop_commands]:
        cli.add_command(c)


_register_commands()

if __name__ == "__main__":
    main()
