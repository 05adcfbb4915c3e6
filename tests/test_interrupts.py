"""Interrupt safety of `exogait optimize`: a signal at a random instant, then --resume, gives
byte-identical best.params, best/timeseries.csv and history.csv; workers die with the parent.

Twenty instants in all: SIGINT, SIGTERM and SIGKILL, on the local executor (in a forked copy of
this process, at a random Python call of the run, and as a real CLI process with two workers)
and on Dask (a real CLI process on a LocalCluster). One uninterrupted reference: the result
does not depend on the executor or the number of workers (test_optimize checks that too).
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path

import pytest

ARGS = ["--scenario", "flat-1.0", "--duration", "0.3", "--popsize", "4", "--seed", "3",
        "--sigma", "0.05", "--max-generations", "3", "--quiet"]
KW = dict(scenario_name="flat-1.0", init_file=None, model_file=None, popsize=4, sigma=0.05,
          max_generations=3, seed=3, start_step=1, duration=0.3, mode="fast", quiet=True)
EXE = [sys.executable, "-m", "exogait.cli", "optimize"]
COMPARED = ("best.params", "best/timeseries.csv", "history.csv")


def outputs(d: Path) -> dict[str, bytes]:
    return {n: (d / n).read_bytes() for n in COMPARED}


def in_fork(fn, kill_at: int | None = None, sig: int = signal.SIGINT) -> int:
    """Run ``fn`` in a forked child; at its ``kill_at``-th Python call, send it ``sig``.

    Returns the child's exit status (negative: killed by that signal).
    """
    pid = os.fork()
    if pid == 0:  # child
        code = 99
        try:
            if kill_at is not None:
                count = [0]

                def prof(_frame, event, _arg):
                    if event in ("call", "c_call"):
                        count[0] += 1
                        if count[0] == kill_at:
                            sys.setprofile(None)
                            os.kill(os.getpid(), sig)

                sys.setprofile(prof)
            fn()
            code = 0
        except BaseException as e:  # noqa: BLE001 - the child reports through its status
            from exogait.errors import ExogaitError, Interrupted

            if isinstance(e, Interrupted | ExogaitError):
                code = e.exit_status
            else:
                traceback.print_exc()
        finally:
            sys.setprofile(None)
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


def count_calls(fn) -> int:
    """Python calls made by ``fn`` (run in a fork, so the count is of a warm process)."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        n = [0]

        def prof(_frame, event, _arg):
            if event in ("call", "c_call"):
                n[0] += 1

        sys.setprofile(prof)
        try:
            fn()
        finally:
            sys.setprofile(None)
            os.write(w, str(n[0]).encode())
            os._exit(0)
    os.close(w)
    data = os.read(r, 64)
    os.waitpid(pid, 0)
    return int(data)


def new_run(d: Path, **over):
    def fn():
        from exogait.optimize.cli_support import run_optimize

        run_optimize(out_dir=str(d), workers=1, executor="local", scheduler=None,
                     resume_dir=None, **{**KW, **over})
    return fn


def resume(d: Path):
    def fn():
        from exogait.optimize.cli_support import run_optimize

        run_optimize(out_dir=None, workers=None, executor=None, scheduler=None, resume_dir=str(d),
                     **{**KW, "max_generations": None})
    return fn


def assert_clean(d: Path) -> None:
    """No temporaries in or beside a finished run folder."""
    inside = sorted(n for n in os.listdir(d) if n.startswith(".") and n != ".exogait-run.json")
    beside = sorted(n for n in os.listdir(d.parent) if n.startswith(f".{d.name}"))
    assert inside == [] and beside == [], (inside, beside)


def finish(d: Path, cli_extra: list[str] | None = None) -> None:
    """After an interruption: --resume if the run folder exists, else start again."""
    if (d / "checkpoint.pkl").exists():
        if cli_extra is None:
            assert in_fork(resume(d)) == 0
        else:
            r = subprocess.run([*EXE, "--resume", str(d), "--quiet", *cli_extra],
                               capture_output=True, text=True, timeout=300)
            assert r.returncode == 0, r.stderr
    else:
        assert not d.exists()
        if cli_extra is None:
            assert in_fork(new_run(d)) == 0
        else:
            r = subprocess.run([*EXE, *ARGS, "--out", str(d), *cli_extra], capture_output=True,
                               text=True, timeout=300)
            assert r.returncode == 0, r.stderr


def warm_up() -> None:
    """Imports, model tables and compiled kernels loaded once here, not in every fork."""
    import cma  # noqa: F401

    import exogait.optimize.cli_support  # noqa: F401
    from exogait.model.loader import default_model_path, load_model
    from exogait.scenario import load_scenario
    from exogait.simulation import simulate

    simulate(load_model(str(default_model_path())), load_scenario("flat-1.0"), duration=0.05)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    warm_up()
    base = tmp_path_factory.mktemp("ref")
    d = base / "ref"
    assert in_fork(new_run(d)) == 0
    calls = count_calls(new_run(base / "counted"))
    assert outputs(base / "counted") == outputs(d)
    return outputs(d), calls


EXPECTED_STATUS = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGKILL: -9}


@pytest.mark.parametrize("seed,sig", [(s, sig) for s, sig in enumerate(
    [signal.SIGINT, signal.SIGTERM, signal.SIGKILL] * 5)])
def test_signal_at_a_random_call_then_resume(tmp_path, reference, seed, sig):
    ref, calls = reference
    at = random.Random(seed).randint(1, calls)
    d = tmp_path / "run"
    rc = in_fork(new_run(d), kill_at=at, sig=sig)
    assert rc in (EXPECTED_STATUS[sig], 0), rc
    print(f"signal {sig} at call {at}/{calls}: status {rc}, generations committed "
          f"{len((d / 'history.csv').read_text().splitlines()) - 1 if d.exists() else None}")
    finish(d)
    assert outputs(d) == ref, f"signal {sig} at call {at} of {calls}"
    assert_clean(d)


def children(pid: int) -> list[int]:
    out = []
    for p in os.listdir("/proc"):
        if p.isdigit():
            try:
                stat = Path(f"/proc/{p}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(p))
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def cli_instant(d: Path, sig: int, delay: float, extra: list[str]) -> tuple[int, list[int]]:
    p = subprocess.Popen([*EXE, *ARGS, "--out", str(d), *extra], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    # the instant: a random delay after the run folder appeared (the forked cases above cover
    # the start-up), so it lands in the generations, their commits or the final simulation
    t0 = time.time()
    while not (d / "checkpoint.pkl").exists() and p.poll() is None and time.time() - t0 < 60:
        time.sleep(0.01)
    time.sleep(delay)
    kids = children(p.pid)
    print(f"signal {sig} {delay:.2f} s after the run folder appeared: {len(kids)} workers, "
          f"{len((d / 'history.csv').read_text().splitlines()) - 1} generations")
    p.send_signal(sig)
    try:
        p.communicate(timeout=30)  # returns only when no process holds its pipes
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail("the optimize process or its workers kept its output pipes open")
    return p.returncode, kids


@pytest.fixture(scope="module")
def cli_reference(tmp_path_factory, reference):
    d = tmp_path_factory.mktemp("cliref") / "ref"
    r = subprocess.run([*EXE, *ARGS, "--out", str(d), "--workers", "2"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert outputs(d) == reference[0]


@pytest.mark.parametrize("seed,sig", [(20, signal.SIGINT), (21, signal.SIGTERM),
                                      (22, signal.SIGKILL)])
def test_local_cli_signal_then_resume_and_no_orphans(tmp_path, reference, cli_reference, seed,
                                                     sig):
    d = tmp_path / "run"
    delay = random.Random(seed).uniform(0.0, 0.4)
    rc, kids = cli_instant(d, sig, delay, ["--workers", "2"])
    # -sig: the signal came while Python was still importing, before exogait's handlers
    assert rc in (EXPECTED_STATUS[sig], 0, -sig), rc
    t0 = time.time()
    while any(alive(k) for k in kids) and time.time() - t0 < 5:
        time.sleep(0.1)
    assert not any(alive(k) for k in kids), "a worker outlived its parent by 5 s"
    finish(d, ["--workers", "2"])
    assert outputs(d) == reference[0]
    assert_clean(d)


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


@pytest.mark.parametrize("seed,sig", [(30, signal.SIGINT), (31, signal.SIGTERM),
                                      (32, signal.SIGKILL), (33, signal.SIGKILL),
                                      (34, signal.SIGINT)])
def test_dask_cli_signal_then_resume(tmp_path, reference, cli_reference, dask_cluster, seed,
                                     sig):
    d = tmp_path / "run"
    extra = ["--executor", "dask", "--scheduler", dask_cluster]
    delay = random.Random(seed).uniform(0.0, 1.5)
    rc, _ = cli_instant(d, sig, delay, extra)
    assert rc in (EXPECTED_STATUS[sig], 0, -sig), rc
    finish(d, extra)
    assert outputs(d) == reference[0]
    assert_clean(d)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_worker_dies_with_a_killed_parent(tmp_path, sig):
    """kill -9 (or SIGTERM) of `optimize` mid-generation: both pool workers gone within 5 s,
    and a caller reading its output gets EOF (no worker holds the pipes)."""
    d = tmp_path / "run"
    p = subprocess.Popen([*EXE, *ARGS[:-1], "--duration", "20", "--workers", "2", "--out",
                          str(d)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    t0 = time.time()
    kids: list[int] = []
    while time.time() - t0 < 60:
        kids = children(p.pid)
        if len(kids) >= 2 and (d / "checkpoint.pkl").exists():
            break
        time.sleep(0.1)
    assert len(kids) >= 2, "the pool never started"
    time.sleep(0.5)
    p.send_signal(sig)
    p.communicate(timeout=10)
    assert p.returncode == EXPECTED_STATUS[sig]
    t0 = time.time()
    while any(alive(k) for k in kids) and time.time() - t0 < 5:
        time.sleep(0.1)
    assert not any(alive(k) for k in kids)


def _echo_chunk(jobs):
    """Stands in for evaluate_chunk: the pool's workers only have to start."""
    return [dict(j) for j in jobs]


def test_signal_while_the_pool_forks_its_workers_is_not_lost():
    """A SIGTERM that lands while the local pool forks its workers (in the parent's after-fork
    hooks, where Python prints "Exception ignored" and drops an exception) is kept and raised
    once the workers are started, not lost with the run left running or hung."""

    def fn():
        from exogait import interrupts
        from exogait.optimize import executors

        signal.alarm(60)  # a hang ends the child by SIGALRM, not the test run
        interrupts.install()
        executors.evaluate_chunk = _echo_chunk
        armed = [True]

        def after_fork_in_parent():
            if armed[0]:
                armed[0] = False
                os.kill(os.getpid(), signal.SIGTERM)
                for _ in range(1000):  # Python runs the handler here, inside the hook
                    pass

        os.register_at_fork(after_in_parent=after_fork_in_parent)
        ex = executors.LocalExecutor(2)
        try:
            ex.map([{"k": k} for k in range(4)])
        finally:
            ex.close(kill=True)

    assert in_fork(fn) == EXPECTED_STATUS[signal.SIGTERM]
