"""End-to-end tests of ``exogait plot | animate | report`` and the figure helpers.

Two kinds of runs: real short simulations (4 s; the walking parameters from the environment
variable EXOGAIT_TEST_PARAMS, else the shipped ``flat-1.0`` set, else ``initial``: with a set
that does not walk, the gait-cycle checks become checks of the one-line error), and synthetic
walking runs written here (periodic signals with known gait events), so that the gait-cycle
figures and the comparison are always exercised.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from exogait.analysis import figures
from exogait.analysis.animation import frame_step, segment_poses
from exogait.analysis.report import build_report, direction
from exogait.errors import ExogaitError
from exogait.model.loader import MUSCLES, load_model
from exogait.scenario import resolve_params_path
from exogait.simulation import column_names

EXE = [sys.executable, "-m", "exogait.cli"]
PNG = b"\x89PNG\r\n\x1a\n"


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*EXE, *args], capture_output=True, text=True, timeout=300)


def walking_params() -> str:
    env = os.environ.get("EXOGAIT_TEST_PARAMS")
    if env:
        return env
    try:
        return str(resolve_params_path("flat-1.0"))
    except ExogaitError:
        return "initial"


def assert_one_line_error(r: subprocess.CompletedProcess, *fragments: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("exogait: error: "), r.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])


@pytest.fixture(scope="module")
def sim_runs(tmp_path_factory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("sim")
    out = []
    for scen in ("flat-1.0", "flat-1.1"):
        d = base / scen
        r = run("simulate", "--scenario", scen, "--params", walking_params(), "--duration", "4",
                "--quiet", "--out", str(d))
        assert r.returncode == 0, r.stderr
        out.append(d)
    return out[0], out[1]


def write_synthetic_run(d: Path, scenario: str, slope: float = 0.0, sol_gain: float = 1.0,
                        period: float = 1.1, duration: float = 6.6) -> Path:
    """A run directory with periodic walking-like signals (stance 62 % of the cycle)."""
    d.mkdir(parents=True)
    t = np.arange(0.0, duration + 1e-9, 0.005)
    cols = {c: np.zeros_like(t) for c in column_names()}
    cols["time_s"] = t
    cols["com_x_m"] = t * 1.0
    cols["com_y_m"] = 0.95 + 0.02 * np.cos(4 * np.pi * t / period)
    cols["com_vx_m_s"] = np.ones_like(t)
    cols["upper_body_x_m"] = t * 1.0
    cols["upper_body_y_m"] = 0.95 + 0.02 * np.cos(4 * np.pi * t / period)
    cols["upper_body_lean_deg"] = 5.0 + 0 * t
    for s, shift in (("r", 0.0), ("l", 0.5)):
        ph = ((t / period) + shift) % 1.0
        stance = ph < 0.62
        f = np.where(stance, np.sin(np.pi * np.minimum(ph / 0.62, 1.0)), 0.0)
        cols[f"{s}_heel_grf_normal_N"] = 500.0 * f * (ph < 0.35)
        cols[f"{s}_toe_grf_normal_N"] = 500.0 * f * (ph >= 0.2)
        cols[f"{s}_grf_y_N"] = cols[f"{s}_heel_grf_normal_N"] + cols[f"{s}_toe_grf_normal_N"]
        cols[f"{s}_grf_x_N"] = 80.0 * f * np.sin(2 * np.pi * ph / 0.62)
        cols[f"{s}_hip_angle_deg"] = 25.0 * np.cos(2 * np.pi * ph)
        cols[f"{s}_knee_angle_deg"] = 30.0 * (1 - np.cos(2 * np.pi * ph)) / 2 + 5.0
        cols[f"{s}_ankle_angle_deg"] = 10.0 * np.sin(2 * np.pi * ph)
        # the toe in swing: a peak after toe-off, a 15 mm low, a higher peak before contact
        cols[f"{s}_toe_clearance_m"] = np.interp(ph, [0.0, 0.62, 0.68, 0.78, 0.95, 1.0],
                                                 [0.0, 0.0, 0.03, 0.015, 0.05, 0.0])
        cols[f"{s}_exo_angle_deg"] = cols[f"{s}_hip_angle_deg"]
        for j in ("hip", "knee", "ankle"):
            cols[f"{s}_{j}_torque_Nm"] = 50.0 * np.sin(2 * np.pi * ph + len(j))
        cols[f"{s}_exo_interaction_torque_Nm"] = 2.0 * np.sin(4 * np.pi * ph)
        for k, m in enumerate(MUSCLES):
            amp = 0.3 + 0.05 * k
            if m == "SOL":
                amp *= sol_gain
            act = 0.02 + amp * np.exp(-(((ph - 0.1 * k) % 1.0 - 0.3) / 0.08) ** 2)
            cols[f"{s}_{m}_activation"] = act
            cols[f"{s}_{m}_excitation"] = act
            cols[f"{s}_{m}_force_N"] = 1500.0 * act
            cols[f"{s}_{m}_metabolic_rate_W"] = 10.0 + 100.0 * act
    names = column_names()
    data = np.column_stack([cols[c] for c in names])
    np.savetxt(d / "timeseries.csv", data, delimiter=",", header=",".join(names), comments="",
               fmt="%.6g")
    summary = {"scenario": scenario, "slope_rad": slope, "total_mass_kg": 75.0,
               "stop_reason": "completed", "fell": False, "simulated_time_s": duration,
               "distance_m": duration, "mean_speed_m_s": 1.0, "target_speed_m_s": 1.0,
               "metabolic_energy_J": 3000.0 * sol_gain,
               "cost_of_transport_J_per_kg_m": 3000.0 * sol_gain / (75.0 * duration),
               "exoskeleton_controller": "transparent", "params": {"K_F_SOL": sol_gain}}
    (d / "summary.json").write_text(json.dumps(summary))
    return d


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("syn")
    return (write_synthetic_run(base / "flat", "flat-1.0"),
            write_synthetic_run(base / "up", "uphill-1.0", slope=0.0997, sol_gain=1.5))


def check_png(p: Path) -> None:
    assert p.stat().st_size > 2000 and p.read_bytes()[:8] == PNG, p


def check_svg(p: Path) -> None:
    head = p.read_text()[:400]
    assert p.stat().st_size > 2000 and "<svg" in head, p


def no_temp_files(d: Path) -> None:
    assert not [p for p in d.iterdir() if p.name.endswith(".tmp")]


def test_plot_one_run_default_folder(synthetic):
    a, _ = synthetic
    r = run("plot", str(a), "--format", "png,svg")
    assert r.returncode == 0, r.stderr
    out = a / "figures"
    check_png(out / "gait_flat-1.0.png")
    check_svg(out / "gait_flat-1.0.svg")
    no_temp_files(out)
    assert not (out / "compare_activations.png").exists()


def test_plot_several_runs_writes_comparisons(synthetic, tmp_path):
    a, b = synthetic
    r = run("plot", str(a), str(b), "--out", str(tmp_path / "f"), "--format", "png",
            "--dpi", "40")
    assert r.returncode == 0, r.stderr
    for name in ("gait_flat-1.0", "gait_uphill-1.0", "compare_activations", "compare_gait"):
        check_png(tmp_path / "f" / f"{name}.png")
    no_temp_files(tmp_path / "f")
    runs = figures.load_runs([a])
    paths = figures.save_figure(figures.panel_figure(runs, "E"), tmp_path / "g" / "e.x",
                                ["pdf", "svg", "png"])
    assert [p.name for p in paths] == ["e.x.pdf", "e.x.svg", "e.x.png"]
    assert paths[0].read_bytes()[:5] == b"%PDF-"
    check_svg(paths[1])
    check_png(paths[2])


def _legend_texts(fig) -> list[str]:
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    return [t.get_text() for lg in legends for t in lg.get_texts()]


def test_figures_label_units_and_name_conditions(synthetic):
    runs = figures.load_runs(synthetic)
    for fig in (figures.gait_figure(runs[0]), figures.gait_figure(runs),
                figures.activation_comparison_figure(runs),
                *(figures.panel_figure(runs, p) for p in figures.PANELS)):
        plotted = [ax for ax in fig.axes if ax.axison]
        assert plotted
        for ax in plotted:
            assert "(" in ax.get_xlabel() and "(" in ax.get_ylabel(), ax.get_title()
        texts = " ".join(_legend_texts(fig))
        assert "flat-1.0" in texts
    texts = " ".join(_legend_texts(figures.activation_comparison_figure(runs)))
    assert "flat-1.0" in texts and "uphill-1.0" in texts
    # one colour per condition, the same in every panel
    fig = figures.gait_figure(runs)
    cols = {ln.get_color() for ax in fig.axes[:7] for ln in ax.get_lines()
            if ln.get_linestyle() == "-"}
    assert cols == set(figures.condition_colours(2))
    # peak bars: the known peaks (0.02 + amplitude), over the 5 complete cycles
    assert runs[0].n_cycles == 5
    assert runs[0].gait.peak_activation["r_SOL"][0] == pytest.approx(0.37, abs=0.005)
    assert runs[1].gait.peak_activation["r_SOL"][0] == pytest.approx(0.545, abs=0.005)


def test_report_of_synthetic_runs_has_directions(synthetic):
    text = build_report(synthetic, animation=False, figures=False)
    assert "id='comparison'" in text
    i = text.index("peak activation SOL")
    row = text[i:text.index("</tr>", i)]
    assert "&#9650; up" in row
    i = text.index("peak activation TA")
    assert "= same" in text[i:text.index("</tr>", i)]
    assert "http://" not in text and "https://" not in text


def test_direction_tolerance():
    assert direction(1.0, 1.01) == "same"
    assert direction(1.0, 1.1) == "up"
    assert direction(1.0, 0.9) == "down"
    assert direction(0.0, 0.004, atol=0.005) == "same"
    assert direction(None, 1.0) == "n/a" and direction(1.0, float("nan")) == "n/a"


def test_segment_geometry_reproduces_centre_of_mass(sim_runs):
    a, _ = sim_runs
    run_ = figures.load_run(a)
    m = load_model()
    o, th = segment_poses(run_.table, m)
    c, s = np.cos(th), np.sin(th)
    com = o + np.stack([c * m.com[:, 0] - s * m.com[:, 1], s * m.com[:, 0] + c * m.com[:, 1]],
                       axis=-1)
    com = (com * m.mass[None, :, None]).sum(axis=1) / m.mass.sum()
    assert np.abs(com[:, 0] - run_.table["com_x_m"]).max() < 1e-5
    assert np.abs(com[:, 1] - run_.table["com_y_m"]).max() < 1e-5


def test_plot_real_run_or_one_line_error(sim_runs, tmp_path):
    a, _ = sim_runs
    n = figures.load_run(a).n_cycles
    r = run("plot", str(a), "--out", str(tmp_path), "--format", "png")
    if n >= 1:
        assert r.returncode == 0, r.stderr
        check_png(tmp_path / "gait_flat-1.0.png")
    else:
        assert_one_line_error(r, "timeseries.csv", "not enough gait cycles")


def test_not_enough_cycles_is_one_line(sim_runs, tmp_path):
    a, _ = sim_runs
    d = tmp_path / "short"
    d.mkdir()
    shutil.copy(a / "summary.json", d / "summary.json")
    lines = (a / "timeseries.csv").read_text().splitlines()[:61]
    (d / "timeseries.csv").write_text("\n".join(lines) + "\n")
    assert_one_line_error(run("plot", str(d)), str(d / "timeseries.csv"),
                          "not enough gait cycles")


def test_user_errors_are_one_line(tmp_path):
    missing = tmp_path / "nope"
    for cmd in (("plot", str(missing)), ("animate", str(missing)),
                ("report", str(missing), "--out", str(tmp_path / "r.html"))):
        assert_one_line_error(run(*cmd), str(missing), "not found")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert_one_line_error(run("plot", str(empty)), str(empty / "timeseries.csv"))
    with pytest.raises(ExogaitError, match="unknown format 'bmp'"):
        figures.parse_formats("png,bmp")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "timeseries.csv").write_text("time_s,com_x_m\n0,x\n")
    (bad / "summary.json").write_text('{"total_mass_kg": 75}')
    with pytest.raises(ExogaitError) as e:
        figures.load_run(bad)
    assert str(bad / "timeseries.csv") in str(e.value) and "\n" not in str(e.value)


def test_animate_gif_in_real_time(sim_runs, tmp_path):
    from PIL import Image

    a, _ = sim_runs
    gif = tmp_path / "walk.gif"
    r = run("animate", str(a), "--out", str(gif), "--duration", "1.2", "--no-mp4",
            "--width", "320")
    assert r.returncode == 0, r.stderr
    assert gif.read_bytes()[:6] == b"GIF89a" and gif.stat().st_size > 5000
    with Image.open(gif) as im:
        assert im.n_frames == 31 and im.info["duration"] == 40  # 0-1.2 s every 40 ms
        assert im.size == (320, 230)
    assert not (tmp_path / "walk.mp4").exists()
    no_temp_files(tmp_path)
    assert frame_step(0.005, 25) == 8 and frame_step(0.005, 50) == 4


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not on PATH")
def test_animate_mp4_where_ffmpeg_exists(sim_runs, tmp_path):
    a, _ = sim_runs
    r = run("animate", str(a), "--out", str(tmp_path / "w.gif"), "--duration", "0.5",
            "--width", "320")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "w.mp4").read_bytes()[4:8] == b"ftyp"


def test_report_two_real_runs(sim_runs, tmp_path):
    a, b = sim_runs
    out = tmp_path / "report.html"
    r = run("report", str(a), str(b), "--out", str(out), "--animation-duration", "0.6",
            "--quiet")
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "http://" not in text and "https://" not in text
    assert "<script" not in text and "<link" not in text
    assert "data:image/png;base64," in text and "data:image/gif;base64," in text
    assert "id='comparison'" in text and "flat-1.0" in text and "flat-1.1" in text
    for key in ("stop reason", "cost of transport", "cadence", "stride length",
                "peak activation SOL"):
        assert key in text
    no_temp_files(tmp_path)


def test_report_compares_each_run_with_adults(synthetic, tmp_path):
    text = build_report(synthetic, animation=False, figures=False)
    i = text.index("id='adults'")
    sec = text[i:text.index("<h2", i)]
    # the synthetic stride is 1.1 s: 109.09 steps/min, inside the 95-115 target; the second
    # run is on a slope, so its verdicts are in parentheses
    i = sec.index("cadence (steps/min)")
    row = sec[i:sec.index("</tr>", i)]
    assert "109.09 ok" in row and "109.09 (ok)" in row
    i = sec.index("minimum toe clearance")
    row = sec[i:sec.index("</tr>", i)]
    # the mid-swing low of both runs (15 mm at a corner the 5-ms samples straddle), shown as a
    # reference: not the swing's 0 at toe-off nor either peak
    lows = [float(c.split("</td>")[0]) for c in row.split("<td>")[1:]]
    assert len(lows) == 2 and all(abs(x - 15.0) < 0.5 for x in lows), lows
    for m in MUSCLES:
        assert f'<td class="l">{m}</td>' in sec
    assert "knee flexion (deg)" in sec and "fore-aft GRF" in sec
    # a run that fell describes no gait: nothing to compare
    fell = write_synthetic_run(tmp_path / "fell", "flat-1.0")
    s = json.loads((fell / "summary.json").read_text())
    (fell / "summary.json").write_text(json.dumps({**s, "fell": True, "stop_reason": "fell"}))
    text = build_report([fell], animation=False, figures=False)
    assert "Not measured" in text and "the run fell" in text
    # cycles in the last seconds but none complete after 2 s: said, not left out
    short = write_synthetic_run(tmp_path / "short", "flat-1.0", duration=2.5)
    text = build_report([short], animation=False, figures=False)
    assert "no complete right-leg cycle after 2 s" in text
    # no human mass in summary.json: measured per kg of the total mass, and said so
    text = build_report([synthetic[0]], animation=False, figures=False)
    assert "summary.json has no human mass" in text
