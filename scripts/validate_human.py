"""Validation of the shipped gaits against people: writes docs/validation.md and its figure.

For each scenario (its shipped gait, delays as the scenario sets them) it simulates 20 s and
reports the gait measures of exogait.analysis.human next to the targets (adult walking, Winter
2009; Perry & Burnfield 2010) with a verdict, the joint angles' R and RMS error against the
normative curves of Fukuchi et al. (2018) (exogait/data/normative), and the robustness runs the
acceptance criteria ask for: 20 s on slopes of -3 % and +3 % around the scenario's own slope,
and a forward and a backward push of 50 N for 0.2 s at t = 5 s, none re-optimised. Then the
paper's reported trends across speeds and slopes (scripts/validation_table.py), and a figure of
the angles against the normative mean +- SD.

Usage: python scripts/validate_human.py [--out docs/validation.md] [--duration 20]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

import exogait
from exogait.analysis.human import (
    ADULT_MIN_TOE_CLEARANCE_MM,
    ANGLE_CURVES,
    COT_TARGET_J_PER_KG_M,
    CURVE_LABELS,
    EMG_AGREE_SHARE,
    EMG_ON_FRACTION,
    KINETIC_CURVES,
    KINETIC_RMS_SHARE,
    METABOLIC_PARTS,
    MIN_TOE_CLEARANCE_LABEL,
    NOISE_SEEDS,
    PUSH_TIMES_S,
    RMS_TARGET_DEG,
    STANCE_POSITIVE_WORK_SHARE,
    TARGET_LABELS,
    angle_errors,
    curve_text,
    emg_timing,
    fibre_work,
    gait_measures,
    joint_work,
    kinetic_errors,
    metabolic_breakdown,
    noise_tolerance,
    normative_angles,
    normative_kinetics,
    on_level_ground,
    push_timing_tolerance,
    robustness,
    target_band,
    target_value_text,
    timing_text,
    verdict_word,
    verdicts,
)
from exogait.control.phases import PHASE_NAMES
from exogait.interop._io import atomic_write_text
from exogait.model.loader import MUSCLES

sys.path.insert(0, str(Path(__file__).parent))
import validation_table  # noqa: E402  (the paper-trend part of this page)

SCENARIOS = ["flat-0.9", "flat-1.0", "flat-1.1", "uphill-1.0"]


def table_head(*labels: str) -> list[str]:
    """The header and rule lines of a Markdown table with these column labels."""
    return ["| " + " | ".join(labels) + " |", "|" + " --- |" * len(labels)]


#: the scenario shown in detail: its energy split by muscle and gait phase, its muscle timing
#: table and figure (the cost-of-transport target's scenario)
DETAIL_SCENARIO = "flat-1.0"


def verdict_mark(ok: bool, flat: bool, yes: str = "ok", no: str = "miss") -> str:
    """:func:`verdict_word`, a miss on flat ground in bold."""
    word = verdict_word(ok, flat, yes, no)
    return f"**{word}**" if flat and not ok else word


def normative_figure(curves: dict[str, dict[str, np.ndarray]], ref: dict[str, np.ndarray],
                     names: tuple[str, ...], shape: tuple[int, int], title: str,
                     path: Path) -> None:
    """The named curves of each gait against a normative table's mean +- SD."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pct = ref["gait_cycle_percent"]
    fig, axes = plt.subplots(*shape, figsize=(12, 3.2 * shape[0] + 0.4), squeeze=False)
    for ax, k in zip(axes.flat, names, strict=True):
        m, sd = ref[f"{k}_mean"], ref[f"{k}_sd"]
        ax.fill_between(pct, m - sd, m + sd, color="0.85", label="adults, mean +- SD")
        ax.plot(pct, m, color="0.4", lw=1)
        for name, c in curves.items():
            ax.plot(np.linspace(0, 100, len(c[k])), c[k], label=name)
        label, unit = CURVE_LABELS[k]
        ax.set_title(f"{label} ({unit})", fontsize=9)
        ax.set_xlabel("gait cycle (%)")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"Shipped gaits (right leg, 20 s, delays on) against {title}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def emg_figure(curves: dict[str, np.ndarray], timing: dict[str, dict], name: str,
               path: Path) -> None:
    """One scenario's activations against the adult EMG windows (moved to its toe-off)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pct = np.linspace(0, 100, len(curves[f"{MUSCLES[0]}_activation"]))
    fig, axes = plt.subplots(1, len(MUSCLES), figsize=(14, 2.6), sharey=True)
    for ax, m in zip(axes, MUSCLES, strict=True):
        for k, (lo, hi) in enumerate(timing[m]["adult_windows"]):
            ax.axvspan(lo, hi, color="0.85", label="adults on" if k == 0 else None)
        ax.plot(pct, curves[f"{m}_activation"], color="C1", label=name)
        ax.set_title(m)
        ax.set_xlabel("gait cycle (%)")
    axes[0].set_ylabel("activation")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{name}: activations (right leg) against adult EMG on-windows "
                 "(Perry 1992, moved to the gait's toe-off)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def kinetics_section(kinetics: dict[str, dict[str, tuple[float, float, bool]]],
                     curves: dict[str, dict[str, np.ndarray]], flat: dict[str, bool],
                     speeds: str) -> list[str]:
    """The kinetic curves against adults (kinetic_errors), as Markdown lines."""
    if not any(kinetics.values()):
        return []
    ref = normative_kinetics()
    L = ["", "## Joint moments, ankle power and ground forces against adults (Bovi et al. 2011)",
         "", "![moments, power and ground forces against the normative bands]"
         "(img/validation_kinetics.png)", "",
         "R and RMS error of the cycle-averaged curve (right leg; muscle moments, extension "
         "and plantarflexion positive; forces per foot, in the world's horizontal and "
         "vertical) against the adults of Bovi et al. (2011, Gait Posture 33:6-13: 20 adults "
         "aged 22-72, level ground, natural speed, about 1.21 m/s, 110 steps/min; "
         "`src/exogait/data/normative/SOURCES.md`). It agrees (ok) when the RMS error is at "
         f"most {KINETIC_RMS_SHARE:g} of the adult curve's range (docs/decisions.md D60); "
         "uphill in parentheses, for information. The rule checks shape and offset more "
         "than size: a curve of the adults' shape at half their peak can pass (ankle power), "
         "so each cell also gives the gait's own range, next to the adults'. The adults walk "
         f"faster than the gaits ({speeds}), and moments, power and force peaks grow with "
         "speed (Bovi et al.'s adults at a very slow 0.84 m/s: ankle power peak 2.10 W/kg, "
         "hip extension moment peak 0.24 N m/kg).", "",
         *table_head("curve (unit)", "adult range", *kinetics)]
    for k in KINETIC_CURVES:
        label, unit = CURVE_LABELS[k]
        m = ref[f"{k}_mean"]
        cells = [f"{curve_text(*e[k][:2])}, range {curves[n][k].min():.2f} to "
                 f"{curves[n][k].max():.2f} " + verdict_mark(e[k][2], flat[n])
                 if e else "-" for n, e in kinetics.items()]
        L.append(f"| {label} ({unit}) | {m.min():.2f} to {m.max():.2f} | "
                 + " | ".join(cells) + " |")
    return L


def _runs(windows: list[tuple[float, float]]) -> str:
    return ", ".join(f"{a:.0f}-{b:.0f}" for a, b in windows) or "never"


def emg_section(emg: dict[str, dict[str, dict]], flat: dict[str, bool]) -> list[str]:
    """When the muscles are on against the adult EMG windows (emg_timing), as Markdown lines."""
    if not any(emg.values()):
        return []
    L = ["", "## Muscle timing against adult EMG", "",
         "When each muscle is on (its cycle-averaged activation above its cycle minimum by "
         f"{EMG_ON_FRACTION:g} of its cycle range; `exogait.analysis.human.emg_timing`, "
         "docs/decisions.md D60) against the adult EMG on-windows of Perry (1992), as "
         "transcribed in OpenSim's `get_emgTimingFromPerry.m` "
         "(`src/exogait/data/normative/SOURCES.md`), moved to the gait's own toe-off (the "
         "stance windows scaled from Perry's 60 % stance to the gait's, the swing windows "
         "likewise). FEM stands for the three vasti, HAM for the three biarticular hamstrings "
         "and GLU for gluteus maximus, each the union of their windows; ILI for Perry's "
         "iliacus. This is activation, which lags excitation (and EMG) by the activation "
         "dynamics. *covered*: the share of the adult on-time that the muscle is on; "
         "*inside*: the share of the muscle's on-time inside the adult on-time; *quiet*: the "
         "share of the adult off-time that the muscle is off; it agrees when all three are at "
         f"least {EMG_AGREE_SHARE:g}. Level-walking windows: uphill in parentheses, for "
         "information.", ""]
    if emg.get(DETAIL_SCENARIO):
        L += [f"At {DETAIL_SCENARIO} (the figure):", "",
              "![activations against adult EMG windows](img/validation_emg.png)", "",
              *table_head("muscle", "on (% cycle)", "adults on (% cycle)", "covered",
                          "inside", "quiet", "verdict")]
        for m, x in emg[DETAIL_SCENARIO].items():
            L.append(f"| {m} | {_runs(x['windows'])} | {_runs(x['adult_windows'])} | "
                     f"{x['covered']:.2f} | {x['inside']:.2f} | {x['quiet']:.2f} | "
                     + verdict_mark(x["agrees"], flat[DETAIL_SCENARIO], "agrees", "differs")
                     + " |")
    L += ["", "Every scenario (covered / inside / quiet):", "", *table_head("muscle", *emg)]
    for m in MUSCLES:
        L.append(f"| {m} | " + " | ".join(
            f"{timing_text(e[m])} {verdict_mark(e[m]['agrees'], flat[n], 'agrees', 'differs')}"
            if e else "-" for n, e in emg.items()) + " |")
    n = {name: sum(x["agrees"] for x in e.values()) for name, e in emg.items() if e}
    L += ["", "Muscles that agree: " + ", ".join(f"{k} {v} of {len(MUSCLES)}"
                                                  for k, v in n.items()) + "."]
    return L


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/validation.md")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--scenarios", nargs="*", default=SCENARIOS)
    a = ap.parse_args()
    model = exogait.load_model()
    bw = model.total_mass * model.gravity
    rows, curves, robust, errors, energy, work, noise = {}, {}, {}, {}, {}, {}, {}
    timing, joints, emg, kinetics = {}, {}, {}, {}
    for name in a.scenarios:
        scen = exogait.load_scenario(name)
        w, src = exogait.load_params(None, scen)
        r = exogait.simulate(model, scen, w, duration=a.duration)
        g = gait_measures(r.timeseries, model.human_mass, bw, human_mass=model.human_mass)
        rows[name] = (r.summary, g, src, scen)
        curves[name] = g.curves
        errors[name] = angle_errors(g) if g.n_cycles else {}
        emg[name] = emg_timing(g) if g.n_cycles else {}
        kinetics[name] = kinetic_errors(g) if g.n_cycles else {}
        robust[name] = robustness(model, name, w, a.duration)
        noise[name] = {k: f"{n} of {len(NOISE_SEEDS)}"
                       for k, n in noise_tolerance(model, name, w, a.duration).items()}
        timing[name] = push_timing_tolerance(model, name, w, a.duration)
        energy[name] = metabolic_breakdown(r.timeseries, model.human_mass)
        work[name] = fibre_work(r.timeseries, model.human_mass, model.l_opt, model.alpha_opt)
        joints[name] = joint_work(r.timeseries, model.human_mass)
    L = ["# Validation against people, and against the paper", "",
         f"Generated by `python scripts/validate_human.py` ({a.duration:g} s per run, default "
         "mode, right leg, every complete gait cycle after 2 s; the scenarios' own settings: "
         "neural delays on). Targets: adult walking as the project states them after Winter "
         "(2009) and Perry & Burnfield (2010); joint angles against Fukuchi et al. (2018, "
         "PeerJ 6:e4640; 24 young adults, treadmill, 1.25 m/s; "
         "`src/exogait/data/normative/SOURCES.md`); joint moments, ankle power and ground "
         "forces against Bovi et al. (2011); muscle timing against Perry (1992). These data "
         "are for validation only: no objective uses them.", "",
         "![joint angles against the normative bands](img/validation_angles.png)", "",
         "## Gait measures against the targets", "",
         *table_head("measure", "target", *rows)]
    ver = {n: verdicts(v[1]) for n, v in rows.items()}
    flat = {n: on_level_ground(rows[n][3].slope) for n in rows}
    for k in TARGET_LABELS:
        cells = []
        for n in rows:
            v, ok = ver[n].get(k, (math.nan, False))
            cells.append(f"{target_value_text(k, v)} {verdict_mark(ok, flat[n])}")
        L.append(f"| {TARGET_LABELS[k]} | {target_band(k)} | " + " | ".join(cells) + " |")
    mtc_mean, mtc_sd = ADULT_MIN_TOE_CLEARANCE_MM
    for k, label in (("ankle_push_off_power_W_per_kg", "ankle push-off power (W/kg), adults "
                      "~2-3.5 (Bovi et al. 2011's mean curve: 3.27)"),
                     ("peak_hip_extension_moment_Nm_per_kg",
                      "peak hip extension moment (N m/kg), adults ~0.5-1.0 (Bovi et al. "
                      "2011's mean curve: 0.35)"),
                     ("stance_percent", "stance (% cycle), adults ~60"),
                     ("min_toe_clearance_mm", f"{MIN_TOE_CLEARANCE_LABEL}, adults "
                      f"{mtc_mean:g} +- {mtc_sd:g} (Schulz 2011), ~13 (Winter 1991)"),
                     ("stride_length_m", "stride length (m)")):
        L.append(f"| {label} | - | " + " | ".join(f"{rows[n][1].scalars.get(k, math.nan):.2f}"
                                                   for n in rows) + " |")
    cots = []
    for n in rows:
        cot = rows[n][0].get("cost_of_transport_J_per_kg_m")
        ok = cot is not None and cot <= COT_TARGET_J_PER_KG_M
        cots.append(f"{cot:.2f} " + ("ok" if ok else "**miss**") if n == "flat-1.0" else
                    f"{cot:.2f}" if cot is not None else "n/a")
    L.append(f"| cost of transport, muscles (J/(kg m), summary.json) | <= "
             f"{COT_TARGET_J_PER_KG_M:g} at flat-1.0 (adults net ~2.0-2.5) | "
             + " | ".join(cots) + " |")
    def speed_cell(n: str) -> str:
        v = rows[n][1].scalars.get("speed_m_s", math.nan)
        ok = abs(v - rows[n][3].target_speed) <= 0.05
        return f"{v:.3f} (target {rows[n][3].target_speed:g}) {'ok' if ok else '**miss**'}"

    L.append("| mean COM speed (m/s) | target +- 0.05 | "
             + " | ".join(speed_cell(n) for n in rows) + " |")
    L += ["", "Verdicts in parentheses: the targets are for flat ground; uphill they are shown "
          "for information. What was tried for the targets missed, and what we believe blocks "
          "them: `optimizations/README.md` (\"What is still missed\"). Cadence here is 120 "
          "over the right leg's mean stride time (the cycles after 2 s); the trends table "
          "below counts both legs' heel strikes over the analysed span, so the two can differ "
          "by a few tenths of a step per minute.", "",
          "## Joint angles against adults (Fukuchi et al. 2018)", "",
          f"R and RMS error of the cycle-averaged angle; target RMS <= {RMS_TARGET_DEG:g} deg "
          "on flat ground.", "",
          "| scenario | hip R | hip RMS (deg) | knee R | knee RMS (deg) | ankle R | "
          "ankle RMS (deg) | verdict |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for n, e in errors.items():
        if not e:
            L.append(f"| {n} | no complete cycle |")
            continue
        ok = all(v[1] <= RMS_TARGET_DEG for v in e.values())
        L.append(f"| {n} | " + " | ".join(f"{r:.2f} | {rms:.1f}" for r, rms in e.values())
                 + f" | {verdict_mark(ok, flat[n])} |")
    v = [rows[n][3].target_speed for n in rows]
    speeds = f"{min(v):g}-{max(v):g} m/s" if min(v) < max(v) else f"{v[0]:g} m/s"
    L += kinetics_section(kinetics, curves, flat, speeds)
    L += ["", "## Robustness (not re-optimised)", "",
          *table_head("scenario", *next(iter(robust.values())))]
    for n, rb in robust.items():
        L.append(f"| {n} | " + " | ".join(rb.values()) + " |")
    L += ["", "Motor noise (scenario `[noise]`, docs/decisions.md D54; not re-optimised, the "
          "gaits were optimised without it): of four seeds, how many walk the whole run with "
          "Gaussian noise of standard deviation `sd` added to every excitation every 5 ms, or "
          "of `cv` times the excitation (signal-dependent):", "",
          *table_head("scenario", *next(iter(noise.values())))]
    for n, nz in noise.items():
        L.append(f"| {n} | " + " | ".join(nz.values()) + " |")
    L += ["", f"Push timing (docs/decisions.md D56; not re-optimised): the robustness pushes at "
          f"{len(PUSH_TIMES_S)} instants, {PUSH_TIMES_S[0]:g} to {PUSH_TIMES_S[-1]:g} s in 0.1 "
          "s steps (about one stride around the 5 s the objective scores); how many the gait "
          "walks, and the instants of those it falls at:", "",
          "| scenario | forward 50 N | backward 50 N |", "| --- | --- | --- |"]

    def timing_cell(falls: list[float]) -> str:
        n = len(PUSH_TIMES_S) - len(falls)
        return f"{n} of {len(PUSH_TIMES_S)}" + (
            " (falls at " + ", ".join(f"{t:g}" for t in falls) + " s)" if falls else "")

    for n, tm in timing.items():
        L.append(f"| {n} | {timing_cell(tm['forward'])} | {timing_cell(tm['backward'])} |")
    L += ["", "## Where the energy goes", "",
          "Metabolic energy of each muscle, both legs, per kg of the human and metre "
          "(`exogait.analysis.human.metabolic_breakdown`: Wang et al. 2012 as the effort term; "
          "the samples after 2 s), so that the muscles add up to the cost of transport of the "
          "same samples (summary.json's `cost_of_transport_human_J_per_kg_m` counts from the "
          "start of the run; the table above, as its `cost_of_transport_J_per_kg_m`, per kg "
          "of the whole model, exoskeleton included):", "",
          *table_head("muscle (J/(kg m))", *energy)]
    for m in MUSCLES:
        L.append(f"| {m} | " + " | ".join(f"{e[f'{m}_J_per_kg_m']:.3f}" for e in energy.values())
                 + " |")
    L.append("| all muscles | "
             + " | ".join(f"{e['total_J_per_kg_m']:.3f}" for e in energy.values()) + " |")
    if DETAIL_SCENARIO in energy:
        e = energy[DETAIL_SCENARIO]
        L += ["", f"The same at {DETAIL_SCENARIO}, split by the gait phase of the muscle's "
              "own leg (the controller's phases, `exogait.control.phases`; J/(kg m), both legs):",
              "", *table_head("muscle", *(p.lower().replace("_", " ") for p in PHASE_NAMES))]
        for m in MUSCLES:
            L.append(f"| {m} | " + " | ".join(f"{e[f'{m}_{p}_J_per_kg_m']:.3f}"
                                               for p in PHASE_NAMES) + " |")
        L.append("| all muscles | " + " | ".join(f"{e[f'{p}_J_per_kg_m']:.3f}"
                                                 for p in PHASE_NAMES) + " |")
    L += ["", "Mechanical work of the muscle fibres (`exogait.analysis.human.fibre_work`: "
          "the muscle-tendon force times the fibre shortening velocity, positive and negative "
          "parts apart, both legs, per kg and metre), and the positive work over the metabolic "
          "energy (the model's own work term, below, uses the contractile element's force):",
          "", *table_head("measure", *work)]
    for key, label in (("positive_J_per_kg_m", "positive fibre work (J/(kg m))"),
                       ("negative_J_per_kg_m", "negative fibre work (J/(kg m))"),
                       ("ILI_positive_J_per_kg_m", "of it ILI, right leg (J/(kg m))"),
                       ("efficiency", "positive work / metabolic energy")):
        L.append(f"| {label} | " + " | ".join(f"{x[key]:.2f}" for x in work.values()) + " |")
    L += ["", "Work of the muscle moments at each joint of the right leg "
          "(`exogait.analysis.human.joint_work`: moment times angular velocity, as an "
          "inverse-dynamics joint power, per kg and metre; stance: the foot carrying more than "
          "20 N), and each joint's share of the leg's positive work in stance next to adults "
          "on level ground (Montgomery & Grabowski 2018, R. Soc. Open Sci. 5:180550: 20 "
          "adults at 1.00-1.50 m/s; the shares did not change with speed; uphill is shown for "
          "information). What it says about the cost: `optimizations/README.md` (\"What holds "
          "the cost of transport\").", "",
          *table_head("measure", "adults", *joints)]
    for j in ("hip", "knee", "ankle"):
        for key, label in ((f"{j}_positive_J_per_kg_m", f"{j}, positive, stride (J/(kg m))"),
                           (f"{j}_negative_J_per_kg_m", f"{j}, negative, stride (J/(kg m))"),
                           (f"{j}_stance_positive_J_per_kg_m",
                            f"{j}, positive, stance (J/(kg m))")):
            L.append(f"| {label} | - | "
                     + " | ".join(f"{x[key]:.3f}" for x in joints.values()) + " |")
    for j in ("ankle", "knee", "hip"):
        L.append(f"| {j} share of the positive stance work | "
                 f"{STANCE_POSITIVE_WORK_SHARE[j]:.2f} | "
                 + " | ".join(f"{x[f'{j}_stance_positive_share']:.2f}" for x in joints.values())
                 + " |")
    L += ["", "The metabolic energy by part (the terms of Wang et al. 2012, both legs; shares):",
          "",
          *table_head("part", *energy)]
    for part in METABOLIC_PARTS:
        L.append(f"| {part.replace('_', ' ')} | " + " | ".join(
            f"{x[part + '_J_per_kg_m'] / x['total_J_per_kg_m']:.2f}" for x in energy.values())
            + " |")
    L += emg_section(emg, flat)
    L += ["", "## Peak activations (mean over cycles) and the paper's trends", ""]
    trend_lines = validation_table.trend_section(a.duration)
    L += trend_lines
    out = Path(a.out)
    (out.parent / "img").mkdir(parents=True, exist_ok=True)
    normative_figure({n: c for n, c in curves.items() if errors[n]}, normative_angles(),
                     ANGLE_CURVES, (1, 3), "Fukuchi et al. 2018 (1.25 m/s)",
                     out.parent / "img" / "validation_angles.png")
    if any(kinetics.values()):
        normative_figure({n: c for n, c in curves.items() if kinetics[n]}, normative_kinetics(),
                         KINETIC_CURVES, (2, 3), "Bovi et al. 2011 (adults, natural speed)",
                         out.parent / "img" / "validation_kinetics.png")
    if emg.get(DETAIL_SCENARIO):
        emg_figure(curves[DETAIL_SCENARIO], emg[DETAIL_SCENARIO],
                   DETAIL_SCENARIO, out.parent / "img" / "validation_emg.png")
    atomic_write_text(out, "\n".join(L) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
