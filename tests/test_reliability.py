"""Nothing lost, nothing silent: output folders, one-line errors with documented exit
statuses, disk full, lost workers and Dask faults, fallen and failed runs flagged."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from importlib import resources
from pathlib import Path

import pytest

from exogait.errors import EnvironmentFailure, ExogaitError

EXE = [sys.executable, "-m", "exogait.cli"]
OPT = ["optimize", "--scenario", "flat-1.0", "--duration", "0.3", "--popsize", "4", "--seed", "3",
       "--sigma", "0.05", "--quiet", "--workers", "1"]


def _pkg(sub: str, name: str) -> Path:
    return Path(str(resources.files("exogait") / sub / name))


@pytest.fixture
def cli(capsys):
    """Run ``exogait ARGS`` in this process: (status, stdout, non-empty stderr lines)."""
    from exogait import interrupts
    from exogait.cli import main

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def run(*args: str):
        capsys.readouterr()
        try:
            main([str(a) for a in args])
            code = 0
        except SystemExit as e:
            code = e.code
        cap = capsys.readouterr()
        return code, cap.out, [ln for ln in cap.err.splitlines() if ln.strip()]

    yield run
    for s, h in saved.items():
        signal.signal(s, h)
    interrupts._installed = False


def one_line(err: list[str], *fragments: str) -> str:
    assert len(err) == 1 and err[0].startswith("exogait: error: "), err
    assert "Traceback" not in err[0]
    for f in fragments:
        assert f in err[0], (f, err[0])
    return err[0]


def sim(out: Path, *extra: str) -> list[str]:
    return ["simulate", "--duration", "0.1", "--quiet", "--out", str(out), *extra]


# -- --out ---------------------------------------------------------------------------------

def test_out_refuses_a_foreign_folder_unless_force(tmp_path, cli):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("precious")
    code, _, err = cli(*sim(out))
    assert code == 2
    one_line(err, "mine", "not an exogait result folder", "--force")
    assert (out / "notes.txt").read_text() == "precious"
    code, _, err = cli(*sim(out), "--force")
    assert code == 0 and (out / "summary.json").exists() and not (out / "notes.txt").exists()


def test_simulate_refuses_an_optimisation_run(tmp_path, cli):
    run = tmp_path / "run"
    run.mkdir()
    for n in ("checkpoint.pkl", "history.csv", "config.json"):
        (run / n).write_text("x")
    (run / "best").mkdir()
    code, _, err = cli(*sim(run))
    assert code == 2
    one_line(err, "exogait optimize", "refusing")
    assert sorted(os.listdir(run)) == ["best", "checkpoint.pkl", "config.json", "history.csv"]


def test_same_command_folder_is_swapped_in_atomically(tmp_path, cli, monkeypatch):
    from exogait.io import outdir

    out = tmp_path / "res"
    assert cli(*sim(out))[0] == 0
    calls = []
    real = outdir._exchange

    def spy(a, b):
        calls.append((Path(a).name, Path(b).name))
        return real(a, b)

    monkeypatch.setattr(outdir, "_exchange", spy)
    (out / "summary.json").write_text("old")
    assert cli(*sim(out))[0] == 0
    assert calls and calls[0][1] == "res", "replaced by one renameat2(RENAME_EXCHANGE)"
    assert json.loads((out / "summary.json").read_text())["simulated_time_s"] == 0.1
    assert sorted(n for n in os.listdir(tmp_path) if n.startswith(".")) == []


def test_two_rename_fallback_recovers_when_cut_between_renames(tmp_path, monkeypatch):
    from exogait.io import outdir

    target, new = tmp_path / "res", tmp_path / ".res.new"
    target.mkdir()
    (target / "a").write_text("old")
    new.mkdir()
    (new / "a").write_text("new")
    monkeypatch.setattr(outdir, "_exchange", lambda a, b: False)
    real_rename, n = os.rename, [0]

    def cut(a, b):
        n[0] += 1
        if n[0] == 2:
            raise KeyboardInterrupt  # killed between the two renames
        real_rename(a, b)

    monkeypatch.setattr(outdir.os, "rename", cut)
    with pytest.raises(KeyboardInterrupt):
        outdir.commit_dir(new, target)
    monkeypatch.setattr(outdir.os, "rename", real_rename)
    assert not target.exists()
    outdir.recover(target)  # what the next writer of --out (or --resume) does first
    assert (target / "a").read_text() == "old"


@pytest.mark.parametrize("out", [".", "..", "./"])
def test_out_dot_is_a_one_line_error(tmp_path, cli, monkeypatch, out):
    work = tmp_path / "w"
    work.mkdir()
    monkeypatch.chdir(work)
    code, _, err = cli(*sim(Path(out)))
    assert code == 2
    one_line(err, "current folder")
    assert os.listdir(work) == [] and sorted(os.listdir(tmp_path)) == ["w"]


def test_a_second_writer_is_refused(tmp_path, cli):
    from exogait.io.outdir import OutLock

    out = tmp_path / "res"
    locker = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from exogait.io.outdir import OutLock
        with OutLock({str(out)!r}):
            print("locked", flush=True)
            time.sleep(60)
        """)], stdout=subprocess.PIPE, text=True)
    try:
        assert locker.stdout.readline().strip() == "locked"
        code, _, err = cli(*sim(out))
        assert code == 2
        one_line(err, "another exogait process")
        code, _, err = cli(*OPT, "--max-generations", "1", "--out", str(out))
        assert code == 2
        one_line(err, "another exogait process")
        assert not out.exists()
    finally:
        locker.kill()
        locker.wait()
    with OutLock(out):  # released with its holder
        pass
    assert not (tmp_path / ".res.lock").exists()


# -- one-line errors, exit status 2 ------------------------------------------------------------

def _scenario(tmp_path: Path, body: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(body)
    return p


BASE = ('name = "s"\ntarget_speed = 1.0\nduration = 1.0\nparams = "flat-1.0"\n'
        '[exoskeleton]\ncontroller = "transparent"\n')


def _bad_inputs(tmp_path: Path) -> list[tuple[list[str], tuple[str, ...]]]:
    model = _pkg("model", "h0914_exo.toml").read_text()
    init = _pkg("model", "init_gait10.toml").read_text()
    cases: list[tuple[list[str], tuple[str, ...]]] = []
    (tmp_path / "latin1.toml").write_bytes('name = "caf\xe9"\n'.encode("latin-1") + BASE.encode())
    cases.append((["--scenario", tmp_path / "latin1.toml"], ("latin1.toml", "UTF-8")))
    (tmp_path / "init1.toml").write_bytes(init.encode() + b"# \xff\xfe\n")
    s = _scenario(tmp_path, BASE + 'initial_state = "init1.toml"\n'.replace("", ""), "i.toml")
    s.write_text(BASE.replace('[exoskeleton]', 'initial_state = "init1.toml"\n[exoskeleton]'))
    cases.append((["--scenario", s], ("init1.toml", "UTF-8")))
    cases.append((["--scenario", _scenario(tmp_path, BASE.replace("1.0\nduration",
                                                                  f"{10**400}\nduration"),
                                           "big.toml")], ("big.toml", "target_speed")))
    for i, (dl, frag) in enumerate([("[1e300, 0, 0]", "delays[0]"), ("[1e9, 0, 0]", "delays[0]")]):
        cases.append((["--scenario", _scenario(tmp_path, BASE + f"[controller]\ndelays = {dl}\n",
                                               f"d{i}.toml")], (frag, "s")))
    cases.append((["--scenario", _scenario(tmp_path, BASE.replace(
        '[exoskeleton]', f'initial_state = "{"x" * 100_000}"\n[exoskeleton]'), "long.toml")],
        ("long.toml", "initial_state")))
    for i, ctl in enumerate(["os:getcwd", "builtins:max", "builtins:print", ":"]):
        cases.append((["--scenario", _scenario(tmp_path, BASE.replace("transparent", ctl),
                                               f"c{i}.toml")], ("controller",)))
    cases.append((["--scenario", _scenario(tmp_path, BASE + f"deep = {'[' * 100_000}"
                                           f"{']' * 100_000}\n", "deep.toml")], ("deep.toml",)))
    cases.append((["--scenario", _scenario(tmp_path, BASE + "[controller]\nload_treshold = 0.2\n",
                                           "typo.toml")], ("load_treshold", "did you mean",
                                                           "load_threshold")))
    cases.append((["--scenario", _scenario(tmp_path, BASE.split("[exoskeleton]")[0],
                                           "trunc.toml")], ("trunc.toml", "exoskeleton")))
    cases.append((["--scenario", _scenario(tmp_path, BASE.replace(
        "[exoskeleton]", 'initial_state = "air.toml"\n[exoskeleton]'), "a.toml")],
        ("air.toml", "pelvis_ty", "m")))
    (tmp_path / "air.toml").write_text(init.replace("pelvis_ty = 0.95", "pelvis_ty = 100.0"))
    for name, old, new, frags in [
        ("g.toml", "gravity = 9.794", f"gravity = {10**400}", ("g.toml", "gravity")),
        ("gt.toml", "gravity = 9.794", "gravity = 9.794\ngravty = 1.62",
         ("gt.toml", "environment.gravty", "did you mean 'gravity'")),
        ("f.toml", "max_isometric_force = 2241.0", "max_isometric_force = 1e30",
         ("f.toml", "max_isometric_force", "N")),
    ]:
        assert old in model
        (tmp_path / name).write_text(model.replace(old, new, 1))
        cases.append((["--model", tmp_path / name], frags))
    return cases


def test_bad_inputs_are_one_line_errors_with_status_2(tmp_path, cli):
    out = tmp_path / "out"
    for args, frags in _bad_inputs(tmp_path):
        code, _, err = cli(*sim(out), *args)
        assert code == 2, (args[:2], err)
        one_line(err, *frags)
        assert not out.exists(), args


def test_user_controller_that_raises_or_returns_one_number(tmp_path, cli, monkeypatch):
    (tmp_path / "bad_exo.py").write_text(textwrap.dedent("""
        class Raises:
            def reset(self):
                pass
            def __call__(self, t, phases, sensors):
                raise RuntimeError("boom\\nsecond line")
        class One:
            def reset(self):
                pass
            def __call__(self, t, phases, sensors):
                return 5.0
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    for cls, frag in (("Raises", "boom"), ("One", "returned 5.0")):
        s = _scenario(tmp_path, BASE.replace("transparent", f"bad_exo:{cls}"), f"{cls}.toml")
        code, _, err = cli(*sim(out), "--scenario", s)
        assert code == 2
        one_line(err, f"bad_exo:{cls}", frag)
        assert not out.exists()
    sys.modules.pop("bad_exo", None)


# -- failed and fallen runs ------------------------------------------------------------------

def test_a_run_leaving_physical_bounds_is_failed_and_flagged(tmp_path, cli):
    init = _pkg("model", "init_gait10.toml").read_text()
    (tmp_path / "high.toml").write_text(init.replace("pelvis_ty = 0.95", "pelvis_ty = 2.4"))
    s = _scenario(tmp_path, BASE.replace("[exoskeleton]", 'initial_state = "high.toml"\n'
                                         'initial_load = 0.0\n[exoskeleton]'))
    out = tmp_path / "out"
    code, stdout, _ = cli("simulate", "--scenario", s, "--duration", "0.5", "--out", out)
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] and summary["stop_reason"].startswith("out of bounds")
    assert summary["cost_of_transport_J_per_kg_m"] is None
    assert "cost_of_transport_J_per_kg_m" in summary["null_reasons"]
    assert stdout.startswith("FAILED") and "gait metrics withheld" in stdout
    assert "cadence" not in stdout


def test_a_fallen_run_prints_no_gait(tmp_path, cli):
    s = _scenario(tmp_path, BASE + "[controller]\nfall_fraction = 0.999\n")
    out = tmp_path / "out"
    code, stdout, _ = cli("simulate", "--scenario", s, "--duration", "1.0", "--out", out)
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fell"] and not summary["gait_valid"]
    assert stdout.startswith("FELL") and "cadence" not in stdout
    from exogait.analysis.figures import _title, load_run

    assert _title([load_run(out, require_cycles=False)]).startswith("FELL")


def test_summary_never_holds_nan():
    from exogait.io.summary import finish_summary, sanitize

    class M:
        human_mass, total_mass = 70.0, 75.0

    s = finish_summary({"distance_m": float("nan"), "metabolic_energy_J": 10.0,
                        "stop_reason": "non-finite state (q[x_UB] at t = 0.1 s)", "fell": False,
                        "x": [1.0, float("inf")]}, M())
    text = json.dumps(s, allow_nan=False)
    assert s["failed"] and s["distance_m"] is None and s["x"] == [1.0, None]
    assert "distance_m" in s["null_reasons"] and "null" in text
    assert sanitize({"a": 1.0}) == {"a": 1.0}
    ok = finish_summary({"distance_m": 2.0, "metabolic_energy_J": 700.0, "stop_reason":
                         "completed", "fell": False}, M())
    assert ok["cost_of_transport_human_J_per_kg_m"] == pytest.approx(5.0)
    assert ok["exoskeleton_mass_kg"] == pytest.approx(5.0) and ok["gait_valid"]


# -- environment failures: exit status 3, nothing lost -----------------------------------------

def test_disk_full_during_simulate(tmp_path, cli, monkeypatch):
    from exogait.io import results

    def full(_result):
        raise OSError(errno.ENOSPC, "No space left on device", "timeseries.csv")

    monkeypatch.setattr(results, "timeseries_csv", full)
    out = tmp_path / "out"
    code, _, err = cli(*sim(out))
    assert code == 3
    one_line(err, "disk full")
    assert sorted(os.listdir(tmp_path)) == []


def test_disk_full_on_a_real_small_tmpfs(tmp_path):
    """Where the machine allows mounting (root, CAP_SYS_ADMIN): a 300 kB tmpfs."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(mnt)],
                       capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        r = subprocess.run([*EXE, "simulate", "--duration", "2", "--quiet", "--out",
                            str(mnt / "out")], capture_output=True, text=True, timeout=300)
        assert r.returncode == 3, r.stderr
        one_line([ln for ln in r.stderr.splitlines() if ln.strip()], "disk full")
        assert os.listdir(mnt) == []
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_disk_full_during_optimize_keeps_the_checkpoint(tmp_path, cli, monkeypatch):
    from exogait.optimize import runner

    ref = tmp_path / "ref"
    assert cli(*OPT, "--max-generations", "3", "--out", ref)[0] == 0
    real, n = runner._atomic_write_bytes, [0]

    def write(path, data):
        if path.name == "checkpoint.pkl":
            n[0] += 1
            if n[0] == 3:  # generation 2's commit
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
        real(path, data)

    monkeypatch.setattr(runner, "_atomic_write_bytes", write)
    run = tmp_path / "run"
    code, _, err = cli(*OPT, "--max-generations", "3", "--out", run)
    assert code == 3
    one_line(err, "disk full")
    monkeypatch.setattr(runner, "_atomic_write_bytes", real)
    assert len((run / "history.csv").read_text().splitlines()) == 2  # header + generation 1
    assert cli("optimize", "--resume", run, "--quiet")[0] == 0
    for f in ("best.params", "history.csv", "best/timeseries.csv"):
        assert (run / f).read_bytes() == (ref / f).read_bytes(), f


def test_resume_removes_leftovers(tmp_path, cli):
    run = tmp_path / "run"
    assert cli(*OPT, "--max-generations", "1", "--out", run)[0] == 0
    for n in (".checkpoint.pkl.abc", ".history.csv.x1", ".best.params.q.tmp"):
        (run / n).write_bytes(b"x" * 100)
    (run / ".best.exogait-tmp-z").mkdir()
    (run / ".best.exogait-tmp-z" / "timeseries.csv").write_text("x")
    assert cli("optimize", "--resume", run, "--quiet")[0] == 0
    assert sorted(n for n in os.listdir(run) if n.startswith(".")) == [".exogait-run.json"]


def _always_dies(job):
    os._exit(1)


def test_workers_dying_beyond_the_retry_budget(monkeypatch):
    from exogait.optimize import executors

    monkeypatch.setattr(executors, "evaluate_chunk", _always_dies)
    ex = executors.LocalExecutor(2)
    try:
        with pytest.raises(EnvironmentFailure, match="died 5 times"):
            ex.map([{"x": 1}, {"x": 2}])
    finally:
        ex.close(kill=True)
    assert EnvironmentFailure("x").exit_status == 3 and ExogaitError("x").exit_status == 2


# -- Dask ---------------------------------------------------------------------------------------

def test_dask_without_scheduler_or_with_a_closed_port_leaves_nothing(tmp_path, cli):
    out = tmp_path / "out"
    code, _, err = cli(*OPT, "--max-generations", "1", "--executor", "dask", "--out", out)
    assert code == 2
    one_line(err, "--scheduler")
    t0 = time.time()
    code, _, err = cli(*OPT, "--max-generations", "1", "--executor", "dask", "--scheduler",
                       "tcp://127.0.0.1:9", "--worker-timeout", "2", "--out", out)
    assert code == 3 and time.time() - t0 < 30
    assert "cannot connect" in err[-1] and "Traceback" not in "\n".join(err)
    assert sorted(os.listdir(tmp_path)) == []


def test_dask_with_no_workers_waits_visibly_then_fails(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, dashboard_address=None) as cluster:
        out = tmp_path / "out"
        r = subprocess.run([*EXE, *OPT, "--max-generations", "1", "--executor", "dask",
                            "--scheduler", cluster.scheduler_address, "--worker-timeout", "3",
                            "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert "waiting for Dask workers" in lines[0]
    assert lines[-1].startswith("exogait: error:") and "no Dask worker within 3 s" in lines[-1]
    assert "Traceback" not in r.stderr
    assert (out / "checkpoint.pkl").exists()  # resumable once workers are there


def test_dask_scheduler_that_dies_is_one_line_and_status_3(tmp_path):
    pytest.importorskip("distributed")
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--port",
                              "0", "--no-dashboard", "--host", "127.0.0.1"],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        addr = None
        t0 = time.time()
        while addr is None and time.time() - t0 < 60:
            line = sched.stdout.readline()
            if "Scheduler at:" in line:
                addr = line.split("Scheduler at:")[1].strip()
        assert addr, "no scheduler"
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", addr,
                                   "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        out = tmp_path / "out"
        p = subprocess.Popen([*EXE, *OPT[:-2], "--duration", "2", "--max-generations", "50",
                              "--executor", "dask", "--scheduler", addr, "--worker-timeout",
                              "5", "--out", str(out)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        t0 = time.time()
        while not (out / "history.csv").exists() and time.time() - t0 < 120:
            time.sleep(0.1)
        time.sleep(1.0)
        sched.kill()
        _, err = p.communicate(timeout=120)
        worker.kill()
        worker.wait()
    finally:
        sched.kill()
        sched.wait()
    lines = [ln for ln in err.splitlines() if ln.strip() and not ln.startswith("exogait: no Dask")
             and not ln.startswith("exogait: waiting")]
    assert p.returncode == 3, err
    assert len(lines) == 1 and ("lost the Dask cluster" in lines[0]
                                or "no Dask worker" in lines[0]), err
    assert (out / "checkpoint.pkl").exists()


# -- first contact -------------------------------------------------------------------------------

def test_help_and_messages_for_a_new_user(tmp_path, cli):
    code, stdout, _ = cli("optimize", "--help")
    assert code == 0
    for opt in ("--mode", "--executor", "--worker-timeout", "--force"):
        line = next(ln for ln in stdout.splitlines() if ln.strip().startswith(opt))
        assert len(line.split()) > 2, line  # it has a help text
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    assert "exogait[dask]" not in readme
    from exogait.optimize import executors

    assert "exogait[dask]" not in Path(executors.__file__).read_text()


def test_plot_export_report_do_not_overwrite_foreign_files(tmp_path, cli):
    run = tmp_path / "run"
    assert cli("simulate", "--duration", "3", "--quiet", "--out", run)[0] == 0
    figs = tmp_path / "figs"
    figs.mkdir()
    (figs / "gait_flat-1.0.png").write_text("my own picture")
    code, _, err = cli("plot", run, "--out", figs, "--format", "png")
    assert code == 2
    one_line(err, "gait_flat-1.0.png", "--force")
    assert (figs / "gait_flat-1.0.png").read_text() == "my own picture"
    assert cli("plot", run, "--out", figs, "--format", "png", "--force")[0] == 0
    assert cli("plot", run, "--out", figs, "--format", "png")[0] == 0  # its own: replaced
    osim = tmp_path / "osim"
    osim.mkdir()
    (osim / "run.mot").write_text("mine")
    code, _, err = cli("export", run, "--opensim", osim)
    assert code == 2 and (osim / "run.mot").read_text() == "mine"
    page = tmp_path / "page.html"
    page.write_text("<html>mine</html>")
    code, stdout, err = cli("report", run, "--out", page, "--no-animation", "--no-figures",
                            "--quiet")
    assert code == 2 and page.read_text() == "<html>mine</html>"
    code, stdout, err = cli("report", run, "--out", tmp_path / "r.html", "--no-animation",
                            "--no-figures", "--quiet")
    assert code == 0 and stdout == "" and err == []


def test_first_run_says_it_compiles(tmp_path, cli, monkeypatch):
    from exogait.core import jit

    monkeypatch.setattr(jit, "kernels_cached", lambda dispatchers: False)  # a cold cache
    monkeypatch.setattr(jit, "_announced", False)
    code, _, err = cli("simulate", "--duration", "0.1", "--out", tmp_path / "o")
    assert code == 0 and sum("compiling kernels once" in ln for ln in err) == 1
    code, _, err = cli("simulate", "--duration", "0.1", "--out", tmp_path / "o2")
    assert code == 0 and not any("compiling" in ln for ln in err)  # said once per process


def test_optimize_refuses_a_push_window_past_the_run_and_leaves_nothing(tmp_path, cli):
    """A window whose pushes may end after the run (D72) is a user error: exit status 2, one
    line naming the file, the key and the value, and no run folder."""
    obj = tmp_path / "late.toml"
    obj.write_text('name = "late"\n[[term]]\nname = "vel"\ntype = "speed"\nweight = 1.0\n'
                   '[[condition]]\nname = "push"\npush_window = [0.1, 0.25]\n'
                   'set = { perturbation = [{ time = 0.1, duration = 0.1, force = -50.0 }] }\n')
    out = tmp_path / "run"
    code, _, err = cli(*OPT, "--start-step", "2", "--objective", obj, "--out", out)
    assert code == 2
    one_line(err, "late.toml", "condition[0].push_window", "[0.1, 0.25]", "0.35 s",
             "0.3-s run")
    assert not out.exists()
