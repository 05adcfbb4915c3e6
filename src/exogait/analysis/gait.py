"""Gait analysis of a simulated (or any sampled) walk: events, cycles, metrics.

Events come from the vertical-ish ground reaction force of each leg (the summed normal force of
its heel and toe spheres): a heel strike is an upward crossing of ``threshold_N`` (default 20 N,
about 3 % of body weight), a toe-off the next downward crossing. Contacts shorter than
``min_contact_s`` (30 ms: a touch, not a stance) are ignored, and a contact that starts less
than ``min_swing_s`` (0.1 s) after the foot left the ground continues that stance (a bounce, not
a step). A gait cycle (stride) of a leg runs from one heel strike to its next one; cycles are
normalised to 0-100 % in 101 points; averages are over the last ``n_cycles`` complete cycles
(the paper uses 7).

Metrics: cadence (steps/min, both legs' heel strikes), stride time and length (COM displacement
over the stride), speed, stance and swing fractions, peak activation per muscle per cycle, cost of
transport, peak interaction torque.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from exogait.model.loader import MUSCLES, SIDES

THRESHOLD_N = 20.0
MIN_CONTACT_S = 0.03
#: the shortest swing that starts a new gait cycle (s): a foot that bounces off the ground for
#: less (the uphill gait of the twenty-first session lifts its right foot for 10 ms at 2.85 s,
#: 55 ms after it landed) stays in the same stance, so that a bounce does not count as a cycle of
#: a few samples; adults swing about 0.4 s
MIN_SWING_S = 0.1
N_POINTS = 101


@dataclass
class LegEvents:
    """Heel strikes and toe-offs of one leg, as sample indices."""

    heel_strikes: np.ndarray
    toe_offs: np.ndarray


def leg_events(force: np.ndarray, dt: float, threshold: float = THRESHOLD_N,
               min_contact_s: float = MIN_CONTACT_S,
               min_swing_s: float = MIN_SWING_S) -> LegEvents:
    """Heel-strike and toe-off sample indices from a leg's normal force (N).

    Parameters
    ----------
    force : 1-D array, the leg's summed normal ground force per sample.
    dt : sample interval, s.
    threshold : contact threshold, N.
    min_contact_s : contacts shorter than this are ignored.
    min_swing_s : a contact that starts less than this after the last toe-off continues that
        stance (a bounce of the foot, not a new step): its heel strike and the toe-off before
        it are dropped. 0 keeps every contact of ``min_contact_s`` or more.
    """
    on = np.asarray(force) > threshold
    edges = np.diff(on.astype(np.int8))
    ups = list(np.where(edges == 1)[0] + 1)
    downs = list(np.where(edges == -1)[0] + 1)
    hs, to = [], []
    for u in ups:
        nxt = [d for d in downs if d > u]
        d = nxt[0] if nxt else len(on)
        if (d - u) * dt >= min_contact_s:
            if to and len(to) == len(hs) and (u - to[-1]) * dt < min_swing_s:
                to.pop()  # the foot came back down within a bounce: the same stance
            else:
                hs.append(u)
            if nxt:
                to.append(d)
    return LegEvents(np.array(hs, dtype=int), np.array(to, dtype=int))


def normalise_cycle(signal: np.ndarray, start: int, end: int, n: int = N_POINTS) -> np.ndarray:
    """Resample signal[start:end+1] onto n points from 0 to 100 % of the cycle."""
    seg = np.asarray(signal[start:end + 1], dtype=float)
    x = np.linspace(0.0, 1.0, len(seg))
    return np.interp(np.linspace(0.0, 1.0, n), x, seg)


@dataclass
class GaitSummary:
    """Metrics over the analysed cycles of each leg."""

    n_cycles: dict[str, int]
    stride_time_s: dict[str, float]
    stride_length_m: dict[str, float]
    cadence_steps_per_min: float
    speed_m_s: float
    stance_fraction: dict[str, float]
    swing_fraction: dict[str, float]
    peak_activation: dict[str, tuple[float, float]]  # "r_SOL" -> (mean, std) over cycles
    cost_of_transport_J_per_kg_m: float | None
    peak_interaction_torque_Nm: dict[str, float]
    cycles: dict[str, list[tuple[int, int]]] = field(default_factory=dict)

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["peak_activation"] = {k: {"mean": v[0], "std": v[1]}
                                for k, v in self.peak_activation.items()}
        d["cycles"] = {k: [list(c) for c in v] for k, v in self.cycles.items()}
        return d


def cycles_of(events: LegEvents, n_cycles: int | None) -> list[tuple[int, int]]:
    """The last ``n_cycles`` complete (heel strike to heel strike) cycles."""
    hs = events.heel_strikes
    cyc = [(int(a), int(b)) for a, b in zip(hs[:-1], hs[1:], strict=True)]
    return cyc[-n_cycles:] if n_cycles else cyc


def analyse(table: dict[str, np.ndarray], total_mass: float, n_cycles: int | None = 7,
            threshold: float = THRESHOLD_N) -> GaitSummary:
    """Gait metrics from a time-series table (column name -> array, as ``timeseries.csv``).

    Parameters
    ----------
    table : mapping of the exogait output columns.
    total_mass : kg, for the cost of transport.
    n_cycles : analyse the last n complete cycles per leg (None: all).
    """
    t = np.asarray(table["time_s"])
    dt = float(np.median(np.diff(t)))
    com_x = np.asarray(table["com_x_m"])
    n_cyc, stride_t, stride_l, stance, swing, peak_int = {}, {}, {}, {}, {}, {}
    peaks: dict[str, tuple[float, float]] = {}
    all_cycles: dict[str, list[tuple[int, int]]] = {}
    strikes_all = []
    for s in SIDES:
        f = np.asarray(table[f"{s}_heel_grf_normal_N"]) + np.asarray(table[f"{s}_toe_grf_normal_N"])
        ev = leg_events(f, dt, threshold)
        strikes_all.extend(t[ev.heel_strikes])
        cyc = cycles_of(ev, n_cycles)
        all_cycles[s] = cyc
        n_cyc[s] = len(cyc)
        if not cyc:
            stride_t[s] = stride_l[s] = stance[s] = swing[s] = float("nan")
            peak_int[s] = float("nan")
            for m in MUSCLES:
                peaks[f"{s}_{m}"] = (float("nan"), float("nan"))
            continue
        stride_t[s] = float(np.mean([(b - a) * dt for a, b in cyc]))
        stride_l[s] = float(np.mean([com_x[b] - com_x[a] for a, b in cyc]))
        fr = []
        for a, b in cyc:
            offs = [o for o in ev.toe_offs if a < o <= b]
            fr.append(((offs[0] - a) / (b - a)) if offs else 1.0)
        stance[s] = float(np.mean(fr))
        swing[s] = 1.0 - stance[s]
        for m in MUSCLES:
            act = np.asarray(table[f"{s}_{m}_activation"])
            pk = [float(np.max(act[a:b + 1])) for a, b in cyc]
            peaks[f"{s}_{m}"] = (float(np.mean(pk)), float(np.std(pk)))
        tint = np.asarray(table[f"{s}_exo_interaction_torque_Nm"])
        peak_int[s] = float(np.mean([np.max(np.abs(tint[a:b + 1])) for a, b in cyc]))
    strikes_all = np.sort(np.array(strikes_all))
    # cadence over the analysed span: steps per minute from both legs' heel strikes
    if len(strikes_all) >= 2:
        span = [c for s in SIDES for c in all_cycles[s]]
        t0 = min(t[a] for a, _ in span) if span else strikes_all[0]
        t1 = max(t[b] for _, b in span) if span else strikes_all[-1]
        n_steps = np.sum((strikes_all > t0) & (strikes_all <= t1))
        cadence = 60.0 * n_steps / (t1 - t0) if t1 > t0 else float("nan")
        speed = float((np.interp(t1, t, com_x) - np.interp(t0, t, com_x)) / (t1 - t0)) \
            if t1 > t0 else float("nan")
    else:
        cadence = speed = float("nan")
    met = sum(np.asarray(table[f"{s}_{m}_metabolic_rate_W"]) for s in SIDES for m in MUSCLES)
    dist = com_x[-1] - com_x[0]
    cot = float(np.sum(met) * dt / (total_mass * dist)) if dist > 0 else None
    return GaitSummary(n_cyc, stride_t, stride_l, float(cadence), speed, stance, swing, peaks,
                       cot, peak_int, all_cycles)


def read_timeseries(path) -> dict[str, np.ndarray]:
    """Read an exogait ``timeseries.csv`` into a dict of columns."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(header)}
