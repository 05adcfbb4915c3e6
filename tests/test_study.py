"""Design studies (``exogait study``): columns, the zero point, kill -9 and resume, local vs
Dask, human-in-the-loop replay, spec errors, figures and report. Tiny settings throughout
(0.5-1.5 s runs, CMA-ES populations of 3-4, 1-12 generations)."""

from __future__ import annotations

import csv
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from exogait.errors import ExogaitError
from exogait.study.metrics import MAIN_COLUMNS
from exogait.study.plots import (
    MAX_COMBINATIONS,
    pareto_front,
    plot_study,
    reduction_figure,
)
from exogait.study.run import run_study
from exogait.study.spec import list_studies, load_study

EXE = [sys.executable, "-m", "exogait.cli"]

GRID3 = """
scenario = "flat-1.0"
human = "{human}"
duration = 0.5
generations = {generations}
popsize = 4
sigma = 0.05
seed = 3
[weights]
mean_speed = 500.0
[set]
"exoskeleton.controller" = "hip_extension_profile"
[grid]
"exoskeleton.peak_force" = [0, 50, 100]
"""


def write(tmp: Path, name: str, text: str) -> Path:
    p = tmp / name
    p.write_text(text)
    return p


def rows(d: Path) -> list[dict[str, str]]:
    with (d / "study.csv").open() as f:
        return list(csv.DictReader(f))


def header(d: Path) -> list[str]:
    return (d / "study.csv").read_text().splitlines()[0].split(",")


def test_adapted_grid_columns_zero_point_and_dask_matches_local(tmp_path):
    study = write(tmp_path, "g3.toml", GRID3.format(human="adapted", generations=1))
    local = run_study(str(study), str(tmp_path / "local"), workers=1)
    assert header(local)[:len(MAIN_COLUMNS) + 1] == ["exoskeleton.peak_force", *MAIN_COLUMNS]
    r = rows(local)
    assert [x["exoskeleton.peak_force"] for x in r] == ["0", "50", "100"]
    assert all(x["human"] == "adapted" and x["fell"] == "false" for x in r)
    # the zero-assistance point is the unassisted gait itself: no change at all
    assert float(r[0]["metabolic_change_percent"]) == 0.0
    assert float(r[0]["cot_change_percent"]) == 0.0
    assert float(r[0]["device_positive_work_J"]) == 0.0
    assert not (local / "points/000/optimize").exists()
    for k in ("001", "002"):  # re-optimised: one generation each, resumable folders
        with (local / f"points/{k}/optimize/history.csv").open() as f:
            assert len(list(csv.DictReader(f))) == 1
        cfg = json.loads((local / f"points/{k}/optimize/config.json").read_text())
        assert cfg["config"]["weights"] == {"mean_speed": 500.0}  # the [weights] table
    assert float(r[2]["peak_cable_force_N"]) > 0.0
    assert float(r[2]["device_negative_work_J"]) <= 0.0 <= float(r[2]["device_positive_work_J"])

    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        dask_dir = run_study(str(study), str(tmp_path / "dask"), executor="dask",
                             scheduler=cluster.scheduler_address)
    assert (dask_dir / "study.csv").read_bytes() == (local / "study.csv").read_bytes()


def test_sham_baseline_adapts_the_unassisted_gait_with_the_same_budget(tmp_path):
    text = GRID3.format(human="both", generations=1).replace(
        'seed = 3\n', 'seed = 3\nadapted_baseline = "sham"\n')
    out = run_study(str(write(tmp_path, "sham.toml", text)), str(tmp_path / "out"), workers=1)
    r = rows(out)
    fixed = [x for x in r if x["human"] == "fixed"]
    adapted = [x for x in r if x["human"] == "adapted"]
    with (out / "points/sham/optimize/history.csv").open() as f:
        assert len(list(csv.DictReader(f))) == 1  # the same budget as a point
    sham = float(adapted[0]["baseline_metabolic_power_W"])
    assert all(float(x["baseline_metabolic_power_W"]) == sham for x in adapted)
    assert sham != float(fixed[0]["baseline_metabolic_power_W"])  # the base gait's
    # the zero-assistance adapted point is the sham gait itself
    assert float(adapted[0]["metabolic_change_percent"]) == 0.0
    assert float(adapted[0]["metabolic_power_W"]) == sham
    assert float(fixed[0]["metabolic_change_percent"]) == 0.0


def test_kill_9_then_resume_gives_identical_rows(tmp_path):
    study = write(tmp_path, "g3.toml", GRID3.format(human="both", generations=12))
    ref = run_study(str(study), str(tmp_path / "ref"), workers=1)
    killed = tmp_path / "killed"
    p = subprocess.Popen([*EXE, "study", str(study), "--out", str(killed), "--workers", "1",
                          "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    hist = killed / "points/001/optimize/history.csv"
    t0 = time.time()
    while time.time() - t0 < 60 and p.poll() is None:
        # after the first points' checkpoints, inside point 1's re-optimisation
        if hist.exists() and len(hist.read_text().splitlines()) >= 3:
            break
        time.sleep(0.01)
    p.send_signal(signal.SIGKILL)
    p.wait()
    n = len(json.loads((killed / "checkpoint.json").read_text())["rows"])
    assert 1 <= n < 6, "the study must be killed mid-way for this test to mean anything"
    r = subprocess.run([*EXE, "study", "--resume", str(killed), "--workers", "1", "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (killed / "study.csv").read_bytes() == (ref / "study.csv").read_bytes()
    for k in ("001", "002"):
        assert ((killed / f"points/{k}/adapted.params").read_text()
                == (ref / f"points/{k}/adapted.params").read_text())
    got = rows(killed)
    assert [(x["point"], x["human"]) for x in got] == [
        (str(k), h) for k in range(3) for h in ("fixed", "adapted")]
    assert float(got[0]["metabolic_change_percent"]) == 0.0  # fixed, zero force
    assert float(got[1]["metabolic_change_percent"]) == 0.0  # adapted, zero force


HIL = """
scenario = "flat-1.0"
human = "adapted"
duration = 0.5
popsize = 4
sigma = 0.05
[set]
"exoskeleton.controller" = "hip_torque_spline"
[optimize]
"exoskeleton.peak_torque" = [0.0, 20.0]
"exoskeleton.peak_time" = [20.0, 50.0]
generations = 2
popsize = 3
generations_per_evaluation = 1
window = 0.3
noise_percent = 5.0
noise_W = 1.0
minutes_per_evaluation = 2.0
"""


def test_human_in_the_loop_convergence_and_replayed_resume(tmp_path):
    study = write(tmp_path, "hil.toml", HIL)
    full = run_study(str(study), str(tmp_path / "full"), workers=1)
    with (full / "hil.csv").open() as f:
        hil = list(csv.DictReader(f))
    assert len(hil) == 6 and [float(h["trial_minutes"]) for h in hil] == [
        2.0 * (k + 1) for k in range(6)]
    for h in hil:
        assert 0.0 <= float(h["exoskeleton.peak_torque"]) <= 20.0
        assert float(h["measured_metabolic_W"]) != float(h["metabolic_power_W"])  # noisy
    best = [float(h["best_measured_metabolic_W"]) for h in hil]
    assert best == sorted(best, reverse=True)
    assert json.loads((full / "hil_best.json").read_text())["evaluations"] == 6
    assert len(rows(full)) == 6
    # a study killed after 4 evaluations: the search is replayed to the same rows
    part = tmp_path / "part"
    shutil.copytree(full, part)
    st = json.loads((part / "checkpoint.json").read_text())
    st["rows"], st["hil"], st["finished"] = st["rows"][:4], st["hil"][:4], False
    (part / "checkpoint.json").write_text(json.dumps(st))
    for k in ("004", "005"):
        shutil.rmtree(part / "points" / k)
    with pytest.raises(ExogaitError, match="unfinished study.*--resume"):
        run_study(str(study), str(part), workers=1)
    run_study(None, resume_dir=str(part), workers=1)
    for name in ("study.csv", "hil.csv", "hil_best.json"):
        assert (part / name).read_bytes() == (full / name).read_bytes(), name


def test_human_in_the_loop_off_speed_conditions_score_as_falls(tmp_path):
    # a treadmill protocol holds the speed: with a 0.001 % tolerance every condition that
    # walks is off speed, so none can be the best (all score as falls)
    study = write(tmp_path, "hil.toml", HIL + "speed_tolerance_percent = 0.001\n")
    out = run_study(str(study), str(tmp_path / "out"), workers=1)
    with (out / "hil.csv").open() as f:
        hil = list(csv.DictReader(f))
    walked = [h for h in hil if h["fell"] == "false"]
    assert walked and all(h["off_speed"] == "true" for h in walked)
    assert all(abs(float(h["speed_change_percent"])) > 0.001 for h in walked)
    assert all(float(h["best_measured_metabolic_W"]) == 1.0e4 for h in hil)


def test_fixed_2d_grid_figures_pareto_and_report(tmp_path):
    study = write(tmp_path, "g2.toml", """
scenario = "flat-1.0"
human = "fixed"
duration = 1.5
measure_from = 0.3
[set]
"exoskeleton.controller" = "hip_torque_spline"
[grid]
"exoskeleton.peak_torque" = [0.0, 10.0]
"exoskeleton.peak_time" = [20.0, 40.0]
""")
    d = run_study(str(study), str(tmp_path / "s"))
    r = rows(d)
    assert len(r) == 4 and {x["human"] for x in r} == {"fixed"}
    assert float(r[0]["metabolic_change_percent"]) == 0.0
    paths = {p.name for p in plot_study(d, formats="png")}
    assert {"heatmap.png", "pareto.png", "pareto.csv", "curves.png",
            "reduction_exoskeleton.peak_torque.png",
            "reduction_exoskeleton.peak_time.png"} <= paths
    assert (d / "figures/pareto.csv").read_text().startswith("kind,point,human,")
    rep = subprocess.run([*EXE, "report", str(d), "--quiet"], capture_output=True, text=True,
                         timeout=120)
    assert rep.returncode == 0, rep.stderr
    assert "<title>exogait report: study g2" in (d / "report.html").read_text()


def test_reduction_figure_of_scattered_conditions_draws_one_series_per_human():
    # an HIL search gives every point its own combination of the other keys: a line per
    # combination would be a legend of 48 one-point lines; one marker per point instead
    keys = ["exoskeleton.peak_torque", "exoskeleton.peak_time"]
    n = MAX_COMBINATIONS + 5
    rs = [{"point": k, "human": h, "fell": False, "metabolic_change_percent": -k / 10,
           keys[0]: 0.5 * k, keys[1]: 10.0 + k} for k in range(n) for h in ("fixed", "adapted")]

    def series(ax):
        return {ln.get_label(): len(ln.get_xdata()) for ln in ax.get_lines()
                if not ln.get_label().startswith("_")}

    ax = reduction_figure(rs, keys, keys[0]).axes[0]
    assert series(ax) == {"fixed": n, "adapted": n}
    # conditions an HIL protocol scored as falls for leaving the speed: their own hollow series
    ax = reduction_figure(rs, keys, keys[0], frozenset({1, 2})).axes[0]
    assert series(ax) == {"fixed": n - 2, "fixed, off speed (scored as fallen)": 2,
                          "adapted": n - 2, "adapted, off speed (scored as fallen)": 2}
    # a grid with few combinations keeps its lines, one per human and combination
    grid = [r | {keys[1]: 10.0 + r["point"] % 2} for r in rs]
    ax = reduction_figure(grid, keys, keys[0]).axes[0]
    assert len(series(ax)) == 4 and sum(series(ax).values()) == 2 * n


def test_pareto_front():
    def row(k, power, change, fell=False):
        return {"point": k, "human": "fixed", "fell": fell,
                "device_mean_positive_power_W": power, "metabolic_change_percent": change}

    rs = [row(0, 0.0, 0.0), row(1, 5.0, -4.0), row(2, 6.0, -3.0), row(3, 8.0, -9.0),
          row(4, 9.0, -20.0, fell=True)]
    assert [r["point"] for r in pareto_front(rs)] == [0, 1, 3]


@pytest.mark.parametrize(("body", "match"), [
    ('humen = "fixed"', r"humen: unknown key \(did you mean 'human'\?\)"),
    ('human = "adaptd"', r"human: expected one of .*did you mean 'adapted'"),
    ('[optimize]\n"exoskeleton.peak_force" = [0, 1]\n[grid]\n"exoskeleton.peak_force" = [0]',
     r"exactly one of \[grid\]"),
    ('[optimize]\n"exoskeleton.peak_force" = [1, 0]', r"optimize.exoskeleton.peak_force: "
                                                     r"expected \[low, high\]"),
    ('[grid]\n"exoskeleton.peak_force" = []', r"grid.exoskeleton.peak_force: expected a "
                                              r"non-empty list"),
    ('[grid]\n"exoskeleton.peak_forse" = [0, 1]',
     r"point exoskeleton.peak_forse = 0: .*did you mean 'peak_force'"),
    ('[weights]\nmean_sped = 1.0', r"weights.mean_sped: unknown key \(did you mean "
                                    r"'mean_speed'\?\)"),
    ('[weights]\nmean_speed = -1.0', r"weights.mean_speed: must be in"),
    ('human = "adapted"\n[optimize]\n"exoskeleton.peak_force" = [0, 1]\n'
     'speed_tolerance_percent = 0', r"optimize: speed_tolerance_percent: must be in"),
    ('[grid]\n"exoskeleton.peak_force" = [-5]', r"peak_force: must be in \[0, 10000\] N"),
    ('duration = 1.0\nmeasure_from = 2.0\n[grid]\n"exoskeleton.peak_force" = [0]',
     r"measure_from: must be below the duration"),
])
def test_spec_errors_name_file_key_value(tmp_path, body, match):
    head = 'scenario = "flat-1.0"\n[set]\n"exoskeleton.controller" = "hip_extension_profile"\n'
    if "[grid]" not in body and "[optimize]" not in body:
        body = body + '\n[grid]\n"exoskeleton.peak_force" = [0, 1]'
    top, _, tables = body.partition("[")
    p = write(tmp_path, "bad.toml", top + "\n" + head + ("[" + tables if tables else ""))
    with pytest.raises(ExogaitError, match=match) as e:
        load_study(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_spec_error_is_one_line_and_status_2(tmp_path):
    p = write(tmp_path, "bad.toml", GRID3.format(human="adapted", generations=1).replace(
        "peak_force", "peak_forc"))
    r = subprocess.run([*EXE, "study", str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad.toml" in lines[0] and "peak_forc" in lines[0]
    assert "did you mean 'peak_force'" in lines[0]
    assert not (tmp_path / "o").exists()


def test_shipped_studies_are_listed_and_valid():
    names = list_studies()
    assert {"hip-extension-sweep", "hip-timing-grid", "hip-hil-spline"} <= set(names)
    for n in names:
        s = load_study(n)
        assert s.description and s.varied_keys
    assert load_study("hip-hil-spline").optimize is not None
    r = subprocess.run([*EXE, "studies"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "hip-extension-sweep" in r.stdout


def test_metrics_closed_form():
    """Device work and mean power, metabolic power and CoT of a synthetic time series."""
    from types import SimpleNamespace

    import numpy as np

    from exogait.core.record import column_names
    from exogait.study.metrics import point_metrics, with_changes

    n = 401  # 2 s at 5 ms
    t = np.arange(n) * 0.005
    tab = {c: np.zeros(n) for c in column_names()}
    tab["time_s"] = t
    tab["com_x_m"] = 1.2 * t
    tab["r_exo_angle_deg"] = np.rad2deg(0.5 * t)           # 0.5 rad/s
    tab["r_exo_assist_torque_Nm"] = np.where(t < 1.0, -10.0, 4.0)
    tab["l_exo_interaction_torque_Nm"] = -3.0 * np.sin(t)
    tab["r_SOL_metabolic_rate_W"] = np.full(n, 100.0)
    tab["l_GLU_metabolic_rate_W"] = np.full(n, 50.0)
    model = SimpleNamespace(human_mass=75.0, total_mass=80.0, actuator_names=(),
                            actuator_coord=())
    m = point_metrics(tab, model, 0.0, fell=False)
    # rows 1..400 (t in (0, 2]): t < 1 on rows 1..199 -> -5 W, rows 200..400 -> +2 W
    assert m["r_device_negative_work_J"] == pytest.approx(-5.0 * 199 * 0.005)
    assert m["r_device_positive_work_J"] == pytest.approx(2.0 * 201 * 0.005)
    assert m["device_mean_power_W"] == pytest.approx((2.0 * 201 - 5.0 * 199) * 0.005 / 2.0)
    assert m["l_device_positive_work_J"] == 0.0
    assert m["metabolic_power_W"] == pytest.approx(150.0)
    assert m["SOL_metabolic_power_W"] == pytest.approx(100.0)
    assert m["cot_human_J_per_kg_m"] == pytest.approx(150.0 * 2.0 / (75.0 * 2.4))
    assert m["cot_system_J_per_kg_m"] == pytest.approx(150.0 * 2.0 / (80.0 * 2.4))
    assert m["mean_speed_m_s"] == pytest.approx(1.2)
    assert m["peak_interaction_torque_Nm"] == pytest.approx(3.0, abs=1e-4)  # at pi/2
    assert m["peak_assist_torque_Nm_per_kg"] == pytest.approx(10.0 / 75.0)
    ch = with_changes(m, m)
    assert ch["metabolic_change_percent"] == 0.0 and ch["SOL_metabolic_change_percent"] == 0.0
    late = point_metrics(tab, model, 1.0, fell=False)
    assert late["measured_time_s"] == pytest.approx(1.0)
    assert late["r_device_negative_work_J"] == 0.0


def test_user_controller_keyword_swept(tmp_path):
    """A user controller's constructor keyword is a study key like any other."""
    (tmp_path / "my_exo.py").write_text('''
class Constant:
    def __init__(self, force_N=0.0):
        self.force = force_N
    def reset(self):
        pass
    def __call__(self, t, phases, sensors):
        return self.force, self.force
''')
    write(tmp_path, "mine.toml", 'target_speed = 1.0\nparams = "flat-1.0"\n[exoskeleton]\n'
                                 'controller = "my_exo:Constant"\n')
    study = write(tmp_path, "s.toml", 'scenario = "mine.toml"\nduration = 0.5\n[grid]\n'
                                      '"exoskeleton.force_N" = [0.0, 30.0]\n')
    d = run_study(str(study), str(tmp_path / "out"))
    r = rows(d)
    assert [x["exoskeleton.force_N"] for x in r] == ["0", "30"]
    assert float(r[0]["peak_cable_force_N"]) == 0.0
    assert float(r[1]["peak_cable_force_N"]) == pytest.approx(30.0)
    with pytest.raises(ExogaitError, match=r"s2.toml: point exoskeleton.forse_N = 1: .*forse_N"):
        load_study(write(tmp_path, "s2.toml", 'scenario = "mine.toml"\n[grid]\n'
                                              '"exoskeleton.forse_N" = [1]\n'))
