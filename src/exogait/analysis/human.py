"""How human a simulated walk is: the gait measures of a biomechanist, and the project's targets.

:func:`gait_measures` computes, from a run's time series (right leg, every complete gait cycle
after ``settle_s``), the cycle-averaged joint angles, moments, ground forces and ankle power,
and the scalars (trunk lean, hip range, stance knee, push-off, GRF peaks, cadence, stance,
minimum toe clearance, peak activations, saturation, cost of transport). :data:`TARGETS` holds
the acceptance bands of the human-like gaits (adult walking after Winter 2009 and Perry &
Burnfield 2010, as the project's issue states them); :func:`verdicts` checks a run against them.
Normative curves (``exogait/data/normative``) are for validation only: nothing here enters an
objective.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from exogait.analysis.criteria import walked
from exogait.analysis.gait import leg_events
from exogait.control.phases import PHASE_NAMES
from exogait.core.record import JOINTS
from exogait.model.loader import MUSCLES

N_POINTS = 101  # 0..100 % of the cycle
DROP_LEVEL_BW = 0.5  # the loading "drop" is looked for once the force has reached this
#: a foot carries weight (stance) while its normal force exceeds this
STANCE_FORCE_N = 20.0
DEG = math.pi / 180.0


@dataclass
class GaitMeasures:
    """Cycle-averaged curves (101 points, 0-100 % from heel strike) and scalars of one leg."""

    n_cycles: int
    curves: dict[str, np.ndarray] = field(default_factory=dict)
    scalars: dict[str, float] = field(default_factory=dict)


def _cycles(table: dict[str, np.ndarray], side: str,
            settle_s: float) -> tuple[list[tuple[int, int]], np.ndarray]:
    """The heel-strike-to-heel-strike cycles after ``settle_s``, and the leg's toe-offs."""
    t = table["time_s"]
    dt = float(np.median(np.diff(t)))
    f = table[f"{side}_heel_grf_normal_N"] + table[f"{side}_toe_grf_normal_N"]
    ev = leg_events(f, dt, STANCE_FORCE_N)
    hs = [int(h) for h in ev.heel_strikes if t[h] >= settle_s]
    return list(zip(hs[:-1], hs[1:], strict=False)), ev.toe_offs


def _mean_curve(x: np.ndarray, cycles: list[tuple[int, int]]) -> np.ndarray:
    grid = np.linspace(0.0, 1.0, N_POINTS)
    out = [np.interp(grid, np.linspace(0.0, 1.0, b - a + 1), x[a:b + 1]) for a, b in cycles]
    return np.mean(out, axis=0)


def toe_clearances(table: dict[str, np.ndarray], side: str, cycles: list[tuple[int, int]],
                   toe_offs: np.ndarray) -> np.ndarray:
    """Minimum toe clearance of each cycle's swing, m: the lowest height of the toe contact
    sphere above the ground plane between its two peaks of the swing (the first after toe-off,
    the last before heel strike), the trip-prone instant of mid-swing (Winter 1991). Cycles
    without a toe-off, or swings too short to hold two peaks, are skipped."""
    toe = table[f"{side}_toe_clearance_m"]
    out = []
    for a, b in cycles:
        off = toe_offs[(toe_offs > a) & (toe_offs <= b)]
        if not len(off):
            continue
        c = toe[int(off[0]):b + 1]
        if len(c) < 3:
            continue
        half = len(c) // 2
        i1 = int(np.argmax(c[:half]))
        i2 = half + int(np.argmax(c[half:]))
        out.append(float(c[i1:i2 + 1].min()))
    return np.array(out)


def gait_measures(table: dict[str, np.ndarray], body_mass: float, body_weight: float,
                  side: str = "r", settle_s: float = 2.0,
                  human_mass: float | None = None) -> GaitMeasures:
    """The gait measures of one leg (see the module docstring).

    Parameters
    ----------
    table : column name -> array, as ``SimResult.timeseries`` or ``timeseries.csv``.
    body_mass : kg, for the moments and power per kg (the human's mass).
    body_weight : N, for the ground forces in BW.
    """
    cyc, toe_offs = _cycles(table, side, settle_s)
    g = GaitMeasures(len(cyc))
    if len(cyc) < 1:
        return g
    t = table["time_s"]
    dt = float(np.median(np.diff(t)))
    c = g.curves
    c["hip_flexion_deg"] = _mean_curve(table[f"{side}_hip_angle_deg"], cyc)
    c["knee_flexion_deg"] = _mean_curve(table[f"{side}_knee_angle_deg"], cyc)
    c["ankle_dorsiflexion_deg"] = _mean_curve(table[f"{side}_ankle_angle_deg"], cyc)
    c["trunk_lean_deg"] = _mean_curve(table["upper_body_lean_deg"], cyc)
    # muscle moments, extension / plantarflexion positive (the convention of gait reports)
    c["hip_extension_moment_Nm_per_kg"] = _mean_curve(-table[f"{side}_hip_torque_Nm"], cyc) \
        / body_mass
    c["knee_extension_moment_Nm_per_kg"] = _mean_curve(-table[f"{side}_knee_torque_Nm"], cyc) \
        / body_mass
    c["ankle_plantarflexion_moment_Nm_per_kg"] = \
        _mean_curve(-table[f"{side}_ankle_torque_Nm"], cyc) / body_mass
    power = table[f"{side}_ankle_torque_Nm"] * table[f"{side}_ankle_velocity_deg_s"] * DEG
    c["ankle_power_W_per_kg"] = _mean_curve(power, cyc) / body_mass
    c["grf_vertical_bw"] = _mean_curve(table[f"{side}_grf_y_N"], cyc) / body_weight
    c["grf_fore_aft_bw"] = _mean_curve(table[f"{side}_grf_x_N"], cyc) / body_weight
    s = g.scalars
    stance = []
    for a, b in cyc:  # stance ends at the cycle's toe-off (a bounce of the foot does not end it)
        off = toe_offs[(toe_offs > a) & (toe_offs <= b)]
        stance.append((off[0] - a) / (b - a) if len(off) else 1.0)
    s["stance_percent"] = 100.0 * float(np.mean(stance))
    if f"{side}_toe_clearance_m" in table:  # time series written before the column: none
        mtc = toe_clearances(table, side, cyc, toe_offs)
        s["min_toe_clearance_mm"] = 1000.0 * float(np.median(mtc)) if len(mtc) else math.nan
    stride = float(np.mean([(b - a) * dt for a, b in cyc]))
    s["stride_time_s"] = stride
    s["cadence_steps_per_min"] = 120.0 / stride
    s["stride_length_m"] = float(np.mean([table["com_x_m"][b] - table["com_x_m"][a]
                                          for a, b in cyc]))
    lean = c["trunk_lean_deg"]
    s["trunk_lean_mean_deg"] = float(np.mean(lean))
    s["trunk_lean_range_deg"] = float(np.ptp(lean))
    hip = c["hip_flexion_deg"]
    st = int(round(s["stance_percent"]))
    s["hip_min_deg"] = float(hip.min())
    s["hip_max_deg"] = float(hip.max())
    s["hip_min_in_stance_deg"] = float(hip[:st + 1].min())
    s["hip_max_in_swing_deg"] = float(hip[st:].max())
    knee = c["knee_flexion_deg"]
    s["stance_knee_peak_deg"] = float(knee[:max(st // 2, 1) + 1].max())
    s["knee_max_deg"] = float(knee.max())
    ank = c["ankle_dorsiflexion_deg"]
    lo, hi = max(st - 15, 0), min(st + 15, N_POINTS - 1)
    s["ankle_plantarflexion_at_toe_off_deg"] = float(-ank[lo:hi + 1].min())
    grf = c["grf_vertical_bw"]
    half = max(st // 2, 1)
    i1 = int(np.argmax(grf[:half + 1]))
    i2 = half + int(np.argmax(grf[half:st + 1])) if st > half else i1
    s["grf_first_peak_bw"] = float(grf[i1])
    s["grf_second_peak_bw"] = float(grf[i2])
    s["grf_trough_bw"] = float(grf[i1:i2 + 1].min()) if i2 > i1 else float(grf[i1])
    # a drop is a fall after the rise: the lowest force between the first time it reaches
    # 0.5 BW and the first peak (a force rising from zero at contact is not a drop)
    up = int(np.argmax(grf[:i1 + 1] >= DROP_LEVEL_BW)) if grf[i1] >= DROP_LEVEL_BW else i1
    s["grf_min_before_first_peak_bw"] = float(grf[up:i1 + 1].min())
    s["ankle_push_off_power_W_per_kg"] = float(c["ankle_power_W_per_kg"].max())
    s["peak_hip_extension_moment_Nm_per_kg"] = float(c["hip_extension_moment_Nm_per_kg"].max())
    worst = 0.0
    for m in MUSCLES:
        a = table[f"{side}_{m}_activation"]
        c[f"{m}_activation"] = _mean_curve(a, cyc)
        frac = float(np.mean([np.mean(a[x:y] >= 0.99) for x, y in cyc]))
        s[f"peak_activation_{m}"] = float(np.mean([a[x:y + 1].max() for x, y in cyc]))
        worst = max(worst, frac)
    s["saturated_percent_of_cycle"] = 100.0 * worst
    # cost of transport from the metabolic rates over the analysed cycles, muscles only
    a0, b1 = cyc[0][0], cyc[-1][1]
    met = sum(table[f"{sd}_{m}_metabolic_rate_W"][a0:b1] for sd in ("r", "l") for m in MUSCLES)
    dist = table["com_x_m"][b1] - table["com_x_m"][a0]
    mass = human_mass if human_mass is not None else body_mass
    s["cot_J_per_kg_m"] = float(np.sum(met) * dt / (mass * dist)) if dist > 0 else math.nan
    s["speed_m_s"] = float(dist / (t[b1] - t[a0]))
    return g


#: acceptance bands of the human-like gaits on flat ground: scalar -> (low, high) (None: open)
TARGETS: dict[str, tuple[float | None, float | None]] = {
    "trunk_lean_mean_deg": (None, 8.0),
    "trunk_lean_range_deg": (None, 8.0),
    "hip_min_in_stance_deg": (None, -5.0),
    "hip_max_in_swing_deg": (None, 40.0),
    "stance_knee_peak_deg": (10.0, 25.0),
    "ankle_plantarflexion_at_toe_off_deg": (10.0, None),
    "grf_first_peak_bw": (1.0, 1.35),
    "grf_second_peak_bw": (1.0, 1.35),
    "grf_min_before_first_peak_bw": (0.5, None),
    "saturated_percent_of_cycle": (None, 1.0),
    "cadence_steps_per_min": (95.0, 115.0),
}
#: adults' minimum toe clearance on an even floor, mm: mean and SD (Schulz 2011, J Biomech
#: 44:1277; about 13 mm in Winter 1991); a reference shown beside ``min_toe_clearance_mm``,
#: not a target
ADULT_MIN_TOE_CLEARANCE_MM = (11.1, 5.7)
MIN_TOE_CLEARANCE_LABEL = "minimum toe clearance in swing (mm, median over the cycles)"
#: what each target scalar (and the GRF trough check of :func:`verdicts`) is, with its unit
TARGET_LABELS: dict[str, str] = {
    "trunk_lean_mean_deg": "trunk lean, mean (deg)",
    "trunk_lean_range_deg": "trunk lean, peak-to-peak (deg)",
    "hip_min_in_stance_deg": "hip extension in late stance (deg)",
    "hip_max_in_swing_deg": "hip flexion in swing (deg)",
    "stance_knee_peak_deg": "stance knee flexion peak (deg)",
    "ankle_plantarflexion_at_toe_off_deg": "ankle plantarflexion at toe-off (deg)",
    "grf_first_peak_bw": "vertical GRF, first peak (BW)",
    "grf_second_peak_bw": "vertical GRF, second peak (BW)",
    "grf_min_before_first_peak_bw":
        "vertical GRF, lowest between reaching 0.5 BW and the first peak (BW)",
    "grf_trough_below_both_peaks": "vertical GRF, mid-stance trough (BW)",
    "saturated_percent_of_cycle": "time of a muscle at activation >= 0.99 (% cycle)",
    "cadence_steps_per_min": "cadence (steps/min)",
}
#: the curves compared with adults: (what, unit)
CURVE_LABELS: dict[str, tuple[str, str]] = {
    "hip_flexion_deg": ("hip flexion", "deg"),
    "knee_flexion_deg": ("knee flexion", "deg"),
    "ankle_dorsiflexion_deg": ("ankle dorsiflexion", "deg"),
    "hip_extension_moment_Nm_per_kg": ("hip extension moment", "N m/kg"),
    "knee_extension_moment_Nm_per_kg": ("knee extension moment", "N m/kg"),
    "ankle_plantarflexion_moment_Nm_per_kg": ("ankle plantarflexion moment", "N m/kg"),
    "ankle_power_W_per_kg": ("ankle power", "W/kg"),
    "grf_vertical_bw": ("vertical GRF", "BW"),
    "grf_fore_aft_bw": ("fore-aft GRF, forward +", "BW"),
}


def verdict_word(ok: bool, level: bool, yes: str = "ok", no: str = "miss") -> str:
    """A verdict as a word; off level ground in parentheses (the targets and normative data
    are for level walking, so there they are for information)."""
    word = yes if ok else no
    return word if level else f"({word})"


def on_level_ground(slope_rad: float | None) -> bool:
    """Whether a run's slope is level, so that the level-walking targets and normative data
    apply (a missing slope counts as level)."""
    return slope_rad is None or abs(float(slope_rad)) < 1e-12


def curve_text(r: float, rms: float) -> str:
    """An R / RMS pair of :func:`curve_verdicts` as table text."""
    return f"R {r:.2f}, RMS {rms:.2f}"


def timing_text(t: dict) -> str:
    """The three shares of one muscle's :func:`emg_timing` as table text."""
    return f"{t['covered']:.2f} / {t['inside']:.2f} / {t['quiet']:.2f}"


def target_band(key: str) -> str:
    """A target's band as text (e.g. ``10 to 25``, ``>= 10``)."""
    if key == "grf_trough_below_both_peaks":
        return "below both peaks"
    lo, hi = TARGETS[key]
    if lo is not None and hi is not None:
        return f"{lo:g} to {hi:g}"
    return f">= {lo:g}" if lo is not None else f"<= {hi:g}"


def target_value_text(key: str, value: float) -> str:
    """A target scalar as table text: two decimals, more (up to six) where two would round a
    value outside its band onto the band's edge (0.996 BW shown as "0.996", not as a "1.00"
    that reads as met, next to a miss of >= 1)."""
    lo, hi = TARGETS.get(key, (None, None))
    outside = (lo is not None and value < lo) or (hi is not None and value > hi)
    edge = lo if lo is not None and value < lo else hi
    digits = 2
    while outside and digits < 6 and float(f"{value:.{digits}f}") == edge:
        digits += 1
    return f"{value:.{digits}f}"


COT_TARGET_J_PER_KG_M = 3.5  # flat-1.0, muscles only (aim: 3.0)
RMS_TARGET_DEG = 10.0


def verdicts(g: GaitMeasures) -> dict[str, tuple[float, bool]]:
    """Each target scalar's value and whether it is inside its band (plus the GRF trough)."""
    out = {}
    for k, (lo, hi) in TARGETS.items():
        v = g.scalars.get(k, math.nan)
        ok = math.isfinite(v) and (lo is None or v >= lo) and (hi is None or v <= hi)
        out[k] = (v, ok)
    tr = g.scalars.get("grf_trough_bw", math.nan)
    out["grf_trough_below_both_peaks"] = (tr, bool(
        tr < g.scalars.get("grf_first_peak_bw", -1) and
        tr < g.scalars.get("grf_second_peak_bw", -1)))
    return out


def _normative_path(name: str) -> Path:
    return Path(str(resources.files("exogait") / "data" / "normative" / name))


def _normative_csv(name: str) -> dict[str, np.ndarray]:
    with _normative_path(name).open() as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def normative_angles() -> dict[str, np.ndarray]:
    """Adult normative sagittal joint angles (Fukuchi et al. 2018; data/normative/SOURCES.md)."""
    return _normative_csv("angles.csv")


def normative_kinetics() -> dict[str, np.ndarray]:
    """Adult normative joint moments, ankle power and ground forces (Bovi et al. 2011;
    data/normative/SOURCES.md), named as :func:`gait_measures`' curves."""
    return _normative_csv("kinetics.csv")


#: the angle curves compared with adults (normative_angles)
ANGLE_CURVES = ("hip_flexion_deg", "knee_flexion_deg", "ankle_dorsiflexion_deg")
#: the kinetic curves compared with adults (normative_kinetics)
KINETIC_CURVES = ("hip_extension_moment_Nm_per_kg", "knee_extension_moment_Nm_per_kg",
                  "ankle_plantarflexion_moment_Nm_per_kg", "ankle_power_W_per_kg",
                  "grf_vertical_bw", "grf_fore_aft_bw")
#: a kinetic curve agrees with adults when its RMS error is at most this share of the adult
#: mean curve's range (D60; the 10-deg angle target is 16-40 % of the angles' ranges)
KINETIC_RMS_SHARE = 0.2


def curve_errors(g: GaitMeasures, ref: dict[str, np.ndarray],
                 names: tuple[str, ...]) -> dict[str, tuple[float, float]]:
    """(R, RMS error) of each named curve of ``g`` against the mean ``{name}_mean`` of
    ``ref``, a normative table sampled at ``ref["gait_cycle_percent"]``."""
    pct = ref["gait_cycle_percent"]
    out = {}
    for name in names:
        sim = np.interp(pct, np.linspace(0, 100, N_POINTS), g.curves[name])
        m = ref[f"{name}_mean"]
        with np.errstate(invalid="ignore", divide="ignore"):  # a flat curve: R is NaN
            r = float(np.corrcoef(sim, m)[0, 1])
        out[name] = (r, float(np.sqrt(np.mean((sim - m) ** 2))))
    return out


def angle_errors(g: GaitMeasures) -> dict[str, tuple[float, float]]:
    """(R, RMS error in deg) of each joint angle curve against the normative mean, keyed by
    joint (``hip_flexion``, ``knee_flexion``, ``ankle_dorsiflexion``)."""
    e = curve_errors(g, normative_angles(), ANGLE_CURVES)
    return {k.removesuffix("_deg"): v for k, v in e.items()}


def kinetic_errors(g: GaitMeasures) -> dict[str, tuple[float, float, bool]]:
    """(R, RMS error in the curve's unit, agrees) of each :data:`KINETIC_CURVES` curve against
    the normative mean; it agrees when the RMS error is at most :data:`KINETIC_RMS_SHARE` of
    the normative mean's range."""
    ref = normative_kinetics()
    return {k: (r, rms, bool(rms <= KINETIC_RMS_SHARE * float(np.ptp(ref[f"{k}_mean"]))))
            for k, (r, rms) in curve_errors(g, ref, KINETIC_CURVES).items()}


def curve_verdicts(g: GaitMeasures) -> dict[str, tuple[float, float, bool]]:
    """(R, RMS error, agrees) of every curve compared with adults, keyed by curve name: the
    joint angles (agree: RMS at most :data:`RMS_TARGET_DEG`) and :func:`kinetic_errors`."""
    out = {k: (r, rms, bool(rms <= RMS_TARGET_DEG))
           for k, (r, rms) in curve_errors(g, normative_angles(), ANGLE_CURVES).items()}
    out.update(kinetic_errors(g))
    return out


#: a muscle counts as "on" where its cycle-averaged activation exceeds its cycle minimum by
#: this fraction of its cycle range (D60)
EMG_ON_FRACTION = 0.25
#: each of the three shares of an EMG comparison that a verdict "agrees" asks for (D60)
EMG_AGREE_SHARE = 0.5


def normative_emg_windows() -> tuple[dict[str, list[list[tuple[float, float]]]], float]:
    """Adult EMG on-windows (% cycle from heel strike) per model muscle, and the stance
    duration (% cycle) they refer to (Perry 1992; data/normative/SOURCES.md).

    Each model muscle gets one list of windows per adult muscle it stands for (the vasti for
    FEM, ...); its adult on-time is their union.
    """
    data = tomllib.loads(_normative_path("emg_timing.toml").read_text())
    out = {m: [[(float(a), float(b)) for a, b in data["perry"][p]] for p in parts]
           for m, parts in data["model"].items()}
    return out, float(data["meta"]["reference_stance_percent"])


def _on_runs(on: np.ndarray, pct: np.ndarray) -> list[tuple[float, float]]:
    """The runs of True in ``on`` as (first, last) cycle percent."""
    runs, start = [], None
    for i, v in enumerate(on):
        if v and start is None:
            start = i
        if start is not None and (not v or i == len(on) - 1):
            runs.append((float(pct[start]), float(pct[i if v else i - 1])))
            start = None
    return runs


def emg_timing(g: GaitMeasures) -> dict[str, dict]:
    """When each muscle is on, against the adult EMG windows.

    A muscle is on where its cycle-averaged activation exceeds its cycle minimum by
    :data:`EMG_ON_FRACTION` of its cycle range. The adult windows are moved to this gait's own
    toe-off (stance windows scaled from the source's stance duration to the gait's, swing
    windows likewise), and a model muscle standing for several adult muscles takes the union
    of theirs. Times are the 101 points of the cycle, window ends included (so a window counts
    one point more than its length in %). This compares activation, which lags excitation (and
    EMG) by the activation dynamics.

    Per muscle: ``windows`` (the model's on-runs, % cycle), ``adult_windows`` (the adult
    on-runs on the same grid), ``covered`` (the share of the adult on-time the model is on),
    ``inside`` (the share of the model's on-time inside the adult on-time), ``quiet`` (the
    share of the adult off-time the model is off), ``agrees`` (all three at least
    :data:`EMG_AGREE_SHARE`: neither a muscle that is always on nor one that fires at the
    wrong time agrees).
    """
    ref, ref_stance = normative_emg_windows()
    stance = g.scalars["stance_percent"]
    pct = np.linspace(0.0, 100.0, N_POINTS)

    def to_gait(x: float) -> float:
        if x <= ref_stance:
            return x * stance / ref_stance
        return stance + (x - ref_stance) * (100.0 - stance) / (100.0 - ref_stance)

    out = {}
    for m, parts in ref.items():
        a = g.curves[f"{m}_activation"]
        on = a > a.min() + EMG_ON_FRACTION * (a.max() - a.min())
        adult_on = np.zeros(N_POINTS, dtype=bool)
        for lo, hi in (w for windows in parts for w in windows):
            adult_on |= (pct >= to_gait(lo) - 1e-9) & (pct <= to_gait(hi) + 1e-9)
        both = np.count_nonzero(on & adult_on)
        covered = both / max(np.count_nonzero(adult_on), 1)
        inside = both / max(np.count_nonzero(on), 1)
        quiet = np.count_nonzero(~on & ~adult_on) / max(np.count_nonzero(~adult_on), 1)
        out[m] = {"windows": _on_runs(on, pct), "adult_windows": _on_runs(adult_on, pct),
                  "covered": float(covered), "inside": float(inside), "quiet": float(quiet),
                  "agrees": bool(min(covered, inside, quiet) >= EMG_AGREE_SHARE)}
    return out


def _per_kg_metre(table: dict[str, np.ndarray], human_mass: float, after_s: float,
                  who: str) -> tuple[np.ndarray, float]:
    """The samples after ``after_s`` and the factor that turns a sum of their powers (W)
    into work per kg of the human and per metre the centre of mass covered (J/(kg m))."""
    t = table["time_s"]
    keep = t > after_s
    if np.count_nonzero(keep) < 2:
        raise ValueError(f"{who}: no samples after {after_s} s")
    x = table["com_x_m"][keep]
    return keep, float(t[1] - t[0]) / (human_mass * float(x[-1] - x[0]))


def fibre_work(table: dict[str, np.ndarray], human_mass: float, l_opt: np.ndarray,
               alpha_opt: np.ndarray, after_s: float = 2.0) -> dict[str, float]:
    """Mechanical work of the muscle fibres per kg of the human and per metre walked.

    The fibre power of each muscle is ``-F_M v`` (``v``: its fibre velocity, m/s, lengthening
    positive; ``F_M = F_T / cos(alpha)``: the force along the fibre, from the recorded tendon
    force and the pennation of the recorded fibre length, ``l_M sin(alpha) = l_opt
    sin(alpha_opt)``), so shortening under load is positive work. Its positive and negative
    parts are integrated separately over the samples after ``after_s`` and divided by
    ``human_mass`` and the distance the centre of mass covered.

    Parameters
    ----------
    l_opt, alpha_opt : numpy.ndarray
        Optimal fibre length (m) and pennation at it (rad) of every muscle, right leg then left
        (``Model.l_opt``, ``Model.alpha_opt``).

    Returns
    -------
    dict
        ``positive_J_per_kg_m`` and ``negative_J_per_kg_m`` (negative: <= 0) of all muscles of
        both legs, ``efficiency`` (positive work over the metabolic energy of the same
        samples), and ``<M>_positive_J_per_kg_m`` of each right-leg muscle ``M``.
    """
    keep, per_m = _per_kg_metre(table, human_mass, after_s, "fibre_work")
    out = {"positive_J_per_kg_m": 0.0, "negative_J_per_kg_m": 0.0}
    energy = 0.0
    for k_side, side in enumerate(("r", "l")):
        for k, m in enumerate(MUSCLES):
            mu = k_side * len(MUSCLES) + k
            l_m = table[f"{side}_{m}_fiber_length_m"][keep]
            sin_a = np.clip(l_opt[mu] * np.sin(alpha_opt[mu]) / l_m, 0.0, 1.0)
            f_m = table[f"{side}_{m}_force_N"][keep] / np.sqrt(1.0 - sin_a ** 2)
            p = -f_m * table[f"{side}_{m}_fiber_velocity_m_s"][keep]
            pos = float(np.sum(np.clip(p, 0.0, None))) * per_m
            out["positive_J_per_kg_m"] += pos
            out["negative_J_per_kg_m"] += float(np.sum(np.clip(p, None, 0.0))) * per_m
            energy += float(np.sum(table[f"{side}_{m}_metabolic_rate_W"][keep])) * per_m
            if side == "r":
                out[f"{m}_positive_J_per_kg_m"] = pos
    out["efficiency"] = out["positive_J_per_kg_m"] / energy if energy > 0 else math.nan
    return out


#: the four parts of a muscle's metabolic rate, as the time series names them (D20)
METABOLIC_PARTS = ("activation_heat", "maintenance_heat", "shortening_heat", "work_rate")


def metabolic_breakdown(table: dict[str, np.ndarray], human_mass: float,
                        after_s: float = 2.0) -> dict[str, float]:
    """Where the metabolic energy goes: per muscle, per part of the rate and per gait phase.

    Each muscle's recorded metabolic rate and its four parts (:data:`METABOLIC_PARTS`) are
    integrated over the samples after ``after_s``, summed over both legs, and divided by
    ``human_mass`` and the distance the centre of mass covered, so that the muscles' totals add
    up to the cost of transport of the same samples. The per-phase split sorts each leg's
    samples by that leg's own gait phase (``<side>_phase``).

    Returns
    -------
    dict
        ``total_J_per_kg_m``; ``<M>_J_per_kg_m``, ``<M>_<part>_J_per_kg_m`` and
        ``<M>_<PHASE>_J_per_kg_m`` for every muscle ``M``, part and phase name of
        :data:`exogait.control.phases.PHASE_NAMES`; and ``<part>_J_per_kg_m`` and
        ``<PHASE>_J_per_kg_m``, each summed over the muscles.
    """
    keep, per_m = _per_kg_metre(table, human_mass, after_s, "metabolic_breakdown")
    out: dict[str, float] = {"total_J_per_kg_m": 0.0}
    for key in (*METABOLIC_PARTS, *PHASE_NAMES):
        out[f"{key}_J_per_kg_m"] = 0.0
    for m in MUSCLES:
        out[f"{m}_J_per_kg_m"] = 0.0
        for key in (*METABOLIC_PARTS, *PHASE_NAMES):
            out[f"{m}_{key}_J_per_kg_m"] = 0.0
        for side in ("r", "l"):
            rate = table[f"{side}_{m}_metabolic_rate_W"][keep]
            out[f"{m}_J_per_kg_m"] += float(np.sum(rate)) * per_m
            for part in METABOLIC_PARTS:
                out[f"{m}_{part}_J_per_kg_m"] += \
                    float(np.sum(table[f"{side}_{m}_{part}_W"][keep])) * per_m
            phase = table[f"{side}_phase"][keep]
            for k, name in enumerate(PHASE_NAMES):
                out[f"{m}_{name}_J_per_kg_m"] += float(np.sum(rate[phase == k])) * per_m
        out["total_J_per_kg_m"] += out[f"{m}_J_per_kg_m"]
        for key in (*METABOLIC_PARTS, *PHASE_NAMES):
            out[f"{key}_J_per_kg_m"] += out[f"{m}_{key}_J_per_kg_m"]
    return out


#: Share of each joint in one leg's positive joint work over stance on level ground, adults at
#: 1.00-1.50 m/s (Montgomery & Grabowski 2018, R. Soc. Open Sci. 5:180550, abstract: the
#: ratios did not change with speed). For validation only.
STANCE_POSITIVE_WORK_SHARE = {"ankle": 0.42, "knee": 0.22, "hip": 0.33}


def joint_work(table: dict[str, np.ndarray], human_mass: float, side: str = "r",
               after_s: float = 2.0) -> dict[str, float]:
    """Work of the muscle moments at the hip, knee and ankle of one leg, per kg and metre.

    The power at a joint is its muscle moment times its angular velocity (both in the clinical
    sign of the recorded columns, ``<side>_<joint>_torque_Nm`` and ``_velocity_deg_s``), as an
    inverse-dynamics joint power is; the knee-limit torque is not a muscle's and is left out.
    Positive and negative parts are integrated separately over the samples after ``after_s``
    and divided by ``human_mass`` and the distance the centre of mass covered; each is given
    over the whole stride and over stance (the foot's normal force above
    :data:`STANCE_FORCE_N`), with each joint's share of the leg's positive stance work.

    Returns
    -------
    dict
        ``<joint>_positive_J_per_kg_m``, ``<joint>_negative_J_per_kg_m`` (<= 0),
        ``<joint>_stance_positive_J_per_kg_m``, ``<joint>_stance_negative_J_per_kg_m`` and
        ``<joint>_stance_positive_share`` for ``joint`` in hip, knee, ankle.
    """
    keep, per_m = _per_kg_metre(table, human_mass, after_s, "joint_work")
    load = table[f"{side}_heel_grf_normal_N"][keep] + table[f"{side}_toe_grf_normal_N"][keep]
    stance = load > STANCE_FORCE_N
    out: dict[str, float] = {}
    for j in JOINTS:
        p = (table[f"{side}_{j}_torque_Nm"][keep]
             * table[f"{side}_{j}_velocity_deg_s"][keep] * DEG)
        for key, sel in (("", np.ones_like(stance)), ("stance_", stance)):
            out[f"{j}_{key}positive_J_per_kg_m"] = \
                float(np.sum(np.clip(p[sel], 0.0, None))) * per_m
            out[f"{j}_{key}negative_J_per_kg_m"] = \
                float(np.sum(np.clip(p[sel], None, 0.0))) * per_m
    total = sum(out[f"{j}_stance_positive_J_per_kg_m"] for j in JOINTS)
    for j in JOINTS:
        out[f"{j}_stance_positive_share"] = (out[f"{j}_stance_positive_J_per_kg_m"] / total
                                             if total > 0 else math.nan)
    return out


#: the pushes of the robustness cases: 50 N for 0.2 s at t = 5 s, forward and backward
ROBUSTNESS_PUSH = {"time": 5.0, "duration": 0.2, "force": 50.0}


def robustness(model, name: str, params: np.ndarray, duration: float,
               overrides: dict | None = None) -> dict[str, str]:
    """The issue's robustness cases of a gait, not re-optimised: ``"walks"`` or ``"falls at t s"``.

    Slopes of -3 % and +3 % around the scenario's own, and a forward and a backward push of
    :data:`ROBUSTNESS_PUSH`, each simulated for ``duration`` s from scenario ``name`` (with
    ``overrides``, e.g. a record's controller variant) and the reflex parameters ``params``.
    """
    from exogait.scenario import load_scenario
    from exogait.simulation import simulate

    over = dict(overrides or {})
    grade = 100.0 * math.tan(load_scenario(name, over).slope)
    push = ROBUSTNESS_PUSH
    cases = {f"slope {grade - 3:+g} %": {"slope_percent": grade - 3.0},
             f"slope {grade + 3:+g} %": {"slope_percent": grade + 3.0},
             f"push +{push['force']:g} N at {push['time']:g} s": {"perturbation": [dict(push)]},
             f"push -{push['force']:g} N at {push['time']:g} s":
                 {"perturbation": [dict(push, force=-push["force"])]}}
    out = {}
    for label, case in cases.items():
        r = simulate(model, load_scenario(name, {**over, **case}), params, duration=duration,
                     record=False)
        t = r.summary["simulated_time_s"]
        out[label] = "walks" if walked(r.summary, duration) else f"falls at {t:.1f} s"
    return out


#: push instants of the push-timing table (docs/decisions.md D56): 0.6 s either side of the
#: robustness push's 5 s, in 0.1 s steps (about one stride in all: a stride is 1.1-1.4 s)
PUSH_TIMES_S = tuple(round(ROBUSTNESS_PUSH["time"] + 0.1 * k, 1) for k in range(-6, 7))


def push_timing_tolerance(model, name: str, params: np.ndarray, duration: float,
                          times: tuple[float, ...] = PUSH_TIMES_S,
                          overrides: dict | None = None) -> dict[str, list[float]]:
    """The push instants of ``times`` (s) at which the gait falls, for a forward and for a
    backward push of :data:`ROBUSTNESS_PUSH`'s force and duration.

    Scenario ``name`` with ``overrides``, reflex parameters ``params``, not re-optimised,
    ``duration`` s per run. Returns ``{"forward": [...], "backward": [...]}``: the instants
    (s) of the runs that fell or stopped early; empty lists mean it walks every one.
    """
    from exogait.scenario import load_scenario
    from exogait.simulation import simulate

    out: dict[str, list[float]] = {"forward": [], "backward": []}
    for direction, sign in (("forward", 1.0), ("backward", -1.0)):
        for t in times:
            push = dict(ROBUSTNESS_PUSH, time=t, force=sign * ROBUSTNESS_PUSH["force"])
            scen = load_scenario(name, {**(overrides or {}), "perturbation": [push]})
            r = simulate(model, scen, params, duration=duration, record=False)
            if not walked(r.summary, duration):
                out[direction].append(t)
    return out


#: motor-noise levels of the noise-tolerance table (scenario ``[noise]``, docs/decisions.md
#: D54) and the seeds tried at each
NOISE_LEVELS = (("excitation_sd", 0.002), ("excitation_sd", 0.005), ("excitation_sd", 0.01),
                ("excitation_cv", 0.1), ("excitation_cv", 0.2), ("excitation_cv", 0.3))
NOISE_SEEDS = (0, 1, 2, 3)


def noise_tolerance(model, name: str, params: np.ndarray, duration: float,
                    seeds: tuple[int, ...] = NOISE_SEEDS,
                    overrides: dict | None = None) -> dict[str, int]:
    """How many of ``seeds`` walk ``duration`` s at each motor-noise level of
    :data:`NOISE_LEVELS`, keyed ``"sd 0.01"`` / ``"cv 0.2"`` (scenario ``name`` with
    ``overrides``, reflex parameters ``params``, not re-optimised)."""
    from exogait.scenario import load_scenario
    from exogait.simulation import simulate

    out = {}
    for key, level in NOISE_LEVELS:
        n = 0
        for seed in seeds:
            scen = load_scenario(name, {**(overrides or {}),
                                        "noise": {key: level, "seed": seed}})
            r = simulate(model, scen, params, duration=duration, record=False)
            n += int(walked(r.summary, duration))
        out[f"{key.split('_')[1]} {level:g}"] = n
    return out
