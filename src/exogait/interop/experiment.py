"""Compare a simulated walk with experimental sEMG and joint angles (paper sec. 3.3, Figs. 10-11).

Pipeline (as the paper's experiment):

* **EMG** (one column per muscle, sampled at 2000 Hz by default): 2nd-order Butterworth
  high-pass at 10 Hz, full-wave rectification, 2nd-order Butterworth low-pass at 5 Hz, both
  filters zero-phase (``scipy.signal.filtfilt``). Each muscle's envelope is then divided by the
  peak of the same muscle's envelope in a *reference condition* (the paper: flat ground at
  1.0 m/s; the ``reference_emg`` file, by default the same file), processed the same way; the
  peak is the maximum over the whole reference record.
* **Joint angles** (hip, knee, ankle in degrees, clinical convention: hip flexion, knee flexion,
  ankle dorsiflexion positive, 100 Hz by default) are used as they are.
* **Gait cycles** run from one heel strike to the next of the measured leg. Heel strikes come
  from an events column (in the angle file or the EMG file): a 0/1 heel-strike marker, or a
  foot-contact signal (0/1 contact, or a force), whose upward crossings of a threshold (0.5 for
  0/1 data; otherwise 10 % of the signal's range above its minimum) are the heel strikes.
  Cycles whose duration differs from the median by more than 35 % (a missed or extra event)
  are dropped. Both signals are resampled onto 0-100 % of each cycle (101 points) on a common
  time base (the files' ``time`` columns, or sample index / rate, both starting at 0), and the
  last ``n_cycles`` (7) cycles that both records cover are averaged.
* **Simulation**: the same leg's activations and joint angles from the run's ``timeseries.csv``,
  cycles from its ground reaction force (:mod:`exogait.analysis.gait`), last ``n_cycles``
  cycles averaged.
* **Comparison**: Pearson's R between the 101-point mean curves per muscle (activation vs
  normalised EMG) and per joint; per-cycle peaks (mean and std over cycles) and the mean
  curves' peak locations (% of cycle); for joints also the RMS difference of the mean curves.

Column names: muscles by the paper's names ``TA, SOL, GAS, FEM, HAM, GLU, ILI``; joints
``hip, knee, ankle`` (optionally with ``_angle`` or ``_angle_deg``); either with an optional leg
prefix ``r_``/``l_`` (or suffix ``_r``/``_l``; none means the right leg), case-insensitive. All
channels of the files must be of one leg. Other columns are ignored (and reported).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from exogait.analysis import gait
from exogait.errors import ExogaitError
from exogait.interop._io import atomic_write_bytes, atomic_write_text, read_csv_columns
from exogait.model.loader import MUSCLES

JOINTS = ("hip", "knee", "ankle")
N_POINTS = gait.N_POINTS
HIGHPASS_HZ = 10.0
LOWPASS_HZ = 5.0
FILTER_ORDER = 2
DEFAULT_EMG_RATE = 2000.0
DEFAULT_ANGLES_RATE = 100.0
TIME_COLUMNS = ("time", "time_s", "t")
EVENT_COLUMNS = ("heel_strike", "heel_strikes", "hs", "events", "event", "foot_contact",
                 "contact", "r_heel_strike", "l_heel_strike", "r_contact", "l_contact")
MAX_CYCLE_DEVIATION = 0.35
SIDE_NAMES = {"r": "right", "l": "left"}


# ------------------------------------------------------------------------------------------------
# signal processing
# ------------------------------------------------------------------------------------------------


def process_emg(raw: np.ndarray, fs: float, highpass_hz: float = HIGHPASS_HZ,
                lowpass_hz: float = LOWPASS_HZ, order: int = FILTER_ORDER) -> np.ndarray:
    """Linear envelope of raw sEMG: high-pass, full-wave rectification, low-pass (zero-phase).

    Parameters
    ----------
    raw : ndarray
        Samples along axis 0 (one or more channels).
    fs : float
        Sampling rate, Hz.
    highpass_hz, lowpass_hz : float
        Butterworth cut-offs (the paper: 10 Hz and 5 Hz).
    order : int
        Butterworth order of each filter (the paper: 2); ``filtfilt`` doubles it effectively.

    Returns
    -------
    ndarray
        The envelope, same shape as ``raw``.
    """
    from scipy.signal import butter, filtfilt

    x = np.asarray(raw, dtype=float)
    b, a = butter(order, highpass_hz, btype="highpass", fs=fs)
    x = np.abs(filtfilt(b, a, x, axis=0))
    b, a = butter(order, lowpass_hz, btype="lowpass", fs=fs)
    return filtfilt(b, a, x, axis=0)


def heel_strike_indices(signal: np.ndarray, threshold: float | None = None) -> np.ndarray:
    """Sample indices of heel strikes: upward crossings of ``threshold`` by an events signal.

    Parameters
    ----------
    signal : ndarray
        A 0/1 heel-strike marker, a 0/1 contact signal or a contact force.
    threshold : float, optional
        Default 0.5 for 0/1 data, otherwise min + 10 % of the range.
    """
    s = np.asarray(signal, dtype=float)
    if threshold is None:
        if np.all(np.isin(s, (0.0, 1.0))):
            threshold = 0.5
        else:
            threshold = float(s.min() + 0.1 * (s.max() - s.min()))
    on = s > threshold
    return np.nonzero(on[1:] & ~on[:-1])[0] + 1


def resample_cycles(t: np.ndarray, x: np.ndarray, cycles: list[tuple[float, float]],
                    n: int = N_POINTS) -> np.ndarray:
    """Signal ``x(t)`` resampled onto ``n`` points from 0 to 100 % of each (t0, t1) cycle."""
    return np.array([np.interp(np.linspace(a, b, n), t, x) for a, b in cycles]).reshape(
        len(cycles), n)


def pearson_r(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's correlation coefficient; NaN if either curve is constant."""
    a = np.asarray(a, dtype=float) - np.mean(a)
    b = np.asarray(b, dtype=float) - np.mean(b)
    den = math.sqrt(float(np.dot(a, a)) * float(np.dot(b, b)))
    return float(np.dot(a, b) / den) if den > 0 else float("nan")


def regular_cycles(strike_times: np.ndarray) -> tuple[list[tuple[float, float]], int]:
    """Consecutive heel-strike pairs, without those far from the median duration.

    Returns
    -------
    (list of (float, float), int)
        The kept cycles and the number dropped.
    """
    ts = np.sort(np.asarray(strike_times, dtype=float))
    cyc = [(float(a), float(b)) for a, b in zip(ts[:-1], ts[1:], strict=True)]
    if not cyc:
        return [], 0
    med = float(np.median([b - a for a, b in cyc]))
    kept = [c for c in cyc if abs((c[1] - c[0]) - med) <= MAX_CYCLE_DEVIATION * med]
    return kept, len(cyc) - len(kept)


# ------------------------------------------------------------------------------------------------
# files
# ------------------------------------------------------------------------------------------------


_CHANNEL = re.compile(r"^(?:(?P<pre>[rl])_)?(?P<base>[a-z]+?)(?P<suf>_angle(?:_deg)?)?"
                      r"(?:_(?P<post>[rl]))?$")


def parse_channel(name: str, kind: str) -> tuple[str | None, str] | None:
    """(leg or None, canonical name) of a muscle (``kind='emg'``) or joint (``'angles'``) column.

    Returns None for a column that is neither.
    """
    m = _CHANNEL.match(name.strip().lower())
    if not m or (m["pre"] and m["post"]):
        return None
    side = m["pre"] or m["post"]
    base = m["base"]
    if kind == "emg":
        if m["suf"]:
            return None
        up = base.upper()
        return (side, up) if up in MUSCLES else None
    return (side, base) if base in JOINTS else None


@dataclass
class Recording:
    """One experimental file: time base, rate and its recognised channels."""

    path: Path
    time: np.ndarray
    rate: float
    channels: dict[str, np.ndarray]  # canonical name -> samples
    column_of: dict[str, str]  # canonical name -> file column
    side: str | None
    table: dict[str, np.ndarray]
    ignored: list[str] = field(default_factory=list)


def _time_base(path: Path, table: dict[str, np.ndarray], rate: float | None, default: float,
               option: str) -> tuple[np.ndarray, float, str | None]:
    n = len(next(iter(table.values())))
    tcol = next((c for c in table if c.lower() in TIME_COLUMNS), None)
    if tcol is None:
        fs = default if rate is None else float(rate)
        return np.arange(n) / fs, fs, None
    t = table[tcol]
    d = np.diff(t)
    if n < 2 or np.any(d <= 0):
        raise ExogaitError(f"{path}: column {tcol!r}: time must increase strictly")
    fs = 1.0 / float(np.median(d))
    if np.max(np.abs(d * fs - 1.0)) > 0.05:
        raise ExogaitError(f"{path}: column {tcol!r}: samples are not evenly spaced "
                           f"(interval {np.min(d):.6g}..{np.max(d):.6g} s)")
    if rate is not None and abs(fs / rate - 1.0) > 0.01:
        raise ExogaitError(f"{path}: column {tcol!r} gives {fs:.6g} Hz but {option} is "
                           f"{rate:.6g} Hz")
    return t - t[0], fs, tcol


def read_recording(path: str | Path, kind: str, rate: float | None = None,
                   extra_columns: tuple[str, ...] = ()) -> Recording:
    """Read an EMG (``kind='emg'``) or joint-angle (``'angles'``) CSV file.

    Parameters
    ----------
    path : str or Path
        The CSV file (header row; optional time column ``time``/``time_s``/``t`` in s).
    kind : {'emg', 'angles'}
    rate : float, optional
        Sampling rate, Hz; default from the time column, else 2000 (EMG) or 100 (angles).
    extra_columns : tuple of str
        Columns not to report as ignored (an events column).
    """
    p = Path(path)
    what = "EMG file" if kind == "emg" else "joint-angle file"
    if rate is not None and not (rate > 0 and math.isfinite(rate)):
        opt = "--emg-rate" if kind == "emg" else "--angles-rate"
        raise ExogaitError(f"{opt}: must be a positive rate in Hz, got {rate}")
    table = read_csv_columns(p, what)
    default = DEFAULT_EMG_RATE if kind == "emg" else DEFAULT_ANGLES_RATE
    option = "--emg-rate" if kind == "emg" else "--angles-rate"
    t, fs, tcol = _time_base(p, table, rate, default, option)
    channels, column_of, sides, ignored = {}, {}, {}, []
    for col, v in table.items():
        if col == tcol:
            continue
        parsed = parse_channel(col, kind)
        if parsed is None:
            if col not in extra_columns and col.lower() not in EVENT_COLUMNS:
                ignored.append(col)
            continue
        side, name = parsed
        if name in channels:
            raise ExogaitError(f"{p}: columns {column_of[name]!r} and {col!r}: {name} twice "
                               f"(give one leg per file)")
        channels[name], column_of[name], sides[name] = v, col, side or "r"
    if not channels:
        known = ", ".join(MUSCLES if kind == "emg" else JOINTS)
        raise ExogaitError(f"{p}: no {'muscle' if kind == 'emg' else 'joint'} column "
                           f"(expected names like {known}, optionally r_/l_ prefixed)")
    legs = sorted(set(sides.values()))
    if len(legs) > 1:
        a = next(column_of[k] for k, s in sides.items() if s == legs[0])
        b = next(column_of[k] for k, s in sides.items() if s == legs[1])
        raise ExogaitError(f"{p}: columns {a!r} and {b!r} are of different legs "
                           f"(give one leg per file)")
    return Recording(p, t, fs, channels, column_of, legs[0], table, ignored)


# ------------------------------------------------------------------------------------------------
# comparison
# ------------------------------------------------------------------------------------------------


@dataclass
class Comparison:
    """Result of :func:`compare_experiment`.

    ``rows``: one dict per muscle and joint (``kind``, ``name``, ``r`` and peaks); ``curves``:
    per quantity the 101-point mean and std of the simulation and the experiment; ``meta``:
    files, rates, leg, cycle counts, normalisation peaks, ignored columns.
    """

    rows: list[dict]
    curves: dict[str, dict[str, list[float]]]
    meta: dict

    def as_dict(self) -> dict:
        """JSON-ready dict (NaN as None)."""
        return _jsonable({"meta": self.meta, "rows": self.rows, "curves": self.curves})


def _jsonable(o):
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, float | np.floating):
        return None if not math.isfinite(o) else float(o)
    if isinstance(o, np.integer):
        return int(o)
    return o


def _find_events(events: str | None, recs: list[Recording]) -> tuple[Recording, str]:
    if events is not None:
        for r in recs:
            if events in r.table:
                return r, events
        raise ExogaitError(f"--events: column {events!r} not found in "
                           + " or ".join(str(r.path) for r in recs))
    for r in recs:
        for c in r.table:
            if c.lower() in EVENT_COLUMNS:
                return r, c
    raise ExogaitError("no events column (heel_strike, contact, ...) in "
                       + " or ".join(str(r.path) for r in recs)
                       + "; name it with --events")


def simulated_cycles(run: dict[str, np.ndarray], side: str, n_cycles: int | None,
                     where: str | Path = "run") -> list[tuple[int, int]]:
    """The last ``n_cycles`` complete gait cycles (sample index pairs) of a run's leg."""
    for c in ("time_s", f"{side}_heel_grf_normal_N", f"{side}_toe_grf_normal_N"):
        if c not in run:
            raise ExogaitError(f"{where}: column {c!r} missing")
    t = np.asarray(run["time_s"])
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.005
    f = np.asarray(run[f"{side}_heel_grf_normal_N"]) + np.asarray(run[f"{side}_toe_grf_normal_N"])
    cyc = gait.cycles_of(gait.leg_events(f, dt), n_cycles)
    if not cyc:
        raise ExogaitError(f"{where}: no complete gait cycle of the {SIDE_NAMES[side]} leg in "
                           f"{t[-1] - t[0]:.2f} s of simulation (did the model fall?)")
    return cyc


def _curve_stats(curves: np.ndarray) -> dict[str, list[float]]:
    return {"mean": curves.mean(axis=0).tolist(), "std": curves.std(axis=0).tolist()}


def compare_experiment(run: dict[str, np.ndarray], emg: Recording | None,
                       angles: Recording | None, *, events: str | None = None,
                       events_threshold: float | None = None,
                       reference_emg: Recording | None = None, n_cycles: int | None = 7,
                       run_source: str | Path = "run") -> Comparison:
    """Compare a simulated run with processed experimental EMG and joint angles.

    Parameters
    ----------
    run : dict of str to ndarray
        The run's time series (``timeseries.csv`` columns).
    emg, angles : Recording or None
        The experimental files (:func:`read_recording`); at least one.
    events : str, optional
        Events column name (in ``angles`` or ``emg``); default: the first column named like
        ``heel_strike``, ``hs``, ``events``, ``contact`` or ``foot_contact``.
    events_threshold : float, optional
        Threshold of the events signal (see :func:`heel_strike_indices`).
    reference_emg : Recording, optional
        Reference condition for the normalisation; default ``emg`` itself.
    n_cycles : int or None
        Average the last n cycles (None: all).
    run_source : str or Path
        The run's file, for messages.

    Returns
    -------
    Comparison
    """
    recs = [r for r in (angles, emg) if r is not None]
    if not recs:
        raise ExogaitError("give an EMG file (--emg) or a joint-angle file (--angles)")
    sides = {r.side for r in recs}
    if len(sides) > 1:
        raise ExogaitError(f"{emg.path} and {angles.path}: channels of different legs")
    side = recs[0].side
    ev_rec, ev_col = _find_events(events, recs)
    idx = heel_strike_indices(ev_rec.table[ev_col], events_threshold)
    strikes = ev_rec.time[idx]
    cycles, dropped = regular_cycles(strikes)
    t_end = min(float(r.time[-1]) for r in recs)
    cycles = [c for c in cycles if c[1] <= t_end]
    if not cycles:
        raise ExogaitError(f"{ev_rec.path}: column {ev_col!r}: fewer than two heel strikes "
                           f"({len(idx)} found) within the recording")
    if n_cycles:
        cycles = cycles[-n_cycles:]
    sim_cyc = simulated_cycles(run, side, n_cycles, run_source)
    rows: list[dict] = []
    curves: dict[str, dict[str, list[float]]] = {}
    meta = {
        "run": str(run_source), "leg": side, "events_file": str(ev_rec.path),
        "events_column": ev_col, "n_heel_strikes": len(idx), "cycles_dropped_irregular":
        dropped, "n_cycles_experiment": len(cycles), "n_cycles_simulation": len(sim_cyc),
        "experiment_cycles_s": [list(c) for c in cycles],
        "simulation_cycles_s": [[float(run["time_s"][a]), float(run["time_s"][b])]
                                for a, b in sim_cyc],
        "stride_time_s": {"experiment": float(np.mean([b - a for a, b in cycles])),
                          "simulation": float(np.mean([run["time_s"][b] - run["time_s"][a]
                                                       for a, b in sim_cyc]))},
    }
    if emg is not None:
        ref = reference_emg if reference_emg is not None else emg
        _check_filterable(emg)
        if ref is not emg:
            _check_filterable(ref)
        meta.update({"emg_file": str(emg.path), "emg_rate_hz": emg.rate,
                     "reference_emg_file": str(ref.path), "emg_processing": {
                         "highpass_hz": HIGHPASS_HZ, "lowpass_hz": LOWPASS_HZ,
                         "order": FILTER_ORDER, "zero_phase": True,
                         "normalisation": "peak of the reference envelope"},
                     "normalisation_peak": {}, "emg_columns": dict(emg.column_of),
                     "emg_ignored_columns": emg.ignored})
        for m in (m for m in MUSCLES if m in emg.channels):
            if m not in ref.channels:
                raise ExogaitError(f"{ref.path}: no column for {m} (needed to normalise "
                                   f"{emg.path}: {emg.column_of[m]!r})")
            env = process_emg(emg.channels[m], emg.rate)
            ref_env = env if ref is emg else process_emg(ref.channels[m], ref.rate)
            peak = float(np.max(ref_env))
            if not peak > 0:
                raise ExogaitError(f"{ref.path}: column {ref.column_of[m]!r}: zero signal, "
                                   f"cannot normalise")
            meta["normalisation_peak"][m] = peak
            exp = resample_cycles(emg.time, env / peak, cycles)
            sim = _sim_curves(run, f"{side}_{m}_activation", sim_cyc, run_source)
            rows.append(_row("muscle", m, sim, exp))
            curves[m] = {"simulation": _curve_stats(sim), "experiment": _curve_stats(exp)}
    if angles is not None:
        meta.update({"angles_file": str(angles.path), "angles_rate_hz": angles.rate,
                     "angle_columns": dict(angles.column_of),
                     "angles_ignored_columns": angles.ignored})
        for j in (j for j in JOINTS if j in angles.channels):
            exp = resample_cycles(angles.time, angles.channels[j], cycles)
            sim = _sim_curves(run, f"{side}_{j}_angle_deg", sim_cyc, run_source)
            rows.append(_row("joint", j, sim, exp))
            curves[j] = {"simulation": _curve_stats(sim), "experiment": _curve_stats(exp)}
    return Comparison(rows, curves, meta)


def _check_filterable(rec: Recording) -> None:
    if rec.rate <= 2.0 * HIGHPASS_HZ:
        raise ExogaitError(f"{rec.path}: sampling rate {rec.rate:.6g} Hz is too low for the "
                           f"{HIGHPASS_HZ:g} Hz high-pass (give --emg-rate?)")
    if len(rec.time) < 30:
        raise ExogaitError(f"{rec.path}: {len(rec.time)} samples are too few to filter")


def _sim_curves(run, col, cyc, where) -> np.ndarray:
    if col not in run:
        raise ExogaitError(f"{where}: column {col!r} missing")
    return np.array([gait.normalise_cycle(run[col], a, b) for a, b in cyc])


def _row(kind: str, name: str, sim: np.ndarray, exp: np.ndarray) -> dict:
    sm, em = sim.mean(axis=0), exp.mean(axis=0)
    sp, ep = sim.max(axis=1), exp.max(axis=1)
    pct = np.linspace(0.0, 100.0, N_POINTS)
    row = {"kind": kind, "name": name, "r": pearson_r(sm, em),
           "sim_peak_mean": float(sp.mean()), "sim_peak_std": float(sp.std()),
           "exp_peak_mean": float(ep.mean()), "exp_peak_std": float(ep.std()),
           "sim_peak_pct": float(pct[np.argmax(sm)]), "exp_peak_pct": float(pct[np.argmax(em)])}
    if kind == "joint":
        row["sim_min_mean"] = float(sim.min(axis=1).mean())
        row["exp_min_mean"] = float(exp.min(axis=1).mean())
        row["rmse"] = float(np.sqrt(np.mean((sm - em) ** 2)))
    else:
        row["sim_min_mean"] = row["exp_min_mean"] = row["rmse"] = float("nan")
    return row


# ------------------------------------------------------------------------------------------------
# output
# ------------------------------------------------------------------------------------------------

CSV_FIELDS = ("kind", "name", "r", "sim_peak_mean", "sim_peak_std", "exp_peak_mean",
              "exp_peak_std", "sim_peak_pct", "exp_peak_pct", "sim_min_mean", "exp_min_mean",
              "rmse")


def table_csv(comp: Comparison) -> str:
    """The comparison rows as CSV text (NaN as empty)."""
    def fmt(v):
        if isinstance(v, float):
            return "" if not math.isfinite(v) else f"{v:.6g}"
        return str(v)

    lines = [",".join(CSV_FIELDS)]
    lines += [",".join(fmt(r[k]) for k in CSV_FIELDS) for r in comp.rows]
    return "\n".join(lines) + "\n"


def format_table(comp: Comparison) -> str:
    """A short human-readable table: R and peaks per muscle and joint."""
    m = comp.meta
    out = [f"{SIDE_NAMES[m['leg']]} leg: {m['n_cycles_experiment']} experimental cycles "
           f"(stride {m['stride_time_s']['experiment']:.3f} s), {m['n_cycles_simulation']} "
           f"simulated (stride {m['stride_time_s']['simulation']:.3f} s)",
           f"{'':6s} {'R':>6s}  {'sim peak':>15s}  {'exp peak':>15s}  {'peak at %':>9s}"]
    for r in comp.rows:
        rv = "   nan" if not math.isfinite(r["r"]) else f"{r['r']:6.3f}"
        unit = "" if r["kind"] == "muscle" else " deg"
        out.append(f"{r['name']:6s} {rv}  {r['sim_peak_mean']:7.3f}±{r['sim_peak_std']:<6.3f} "
                   f"  {r['exp_peak_mean']:7.3f}±{r['exp_peak_std']:<6.3f}  "
                   f"{r['sim_peak_pct']:3.0f}/{r['exp_peak_pct']:<3.0f}{unit}")
    return "\n".join(out)


def figure_png(comp: Comparison) -> bytes:
    """A PNG figure: mean ± std curves of simulation and experiment per muscle and joint."""
    try:
        import matplotlib
    except ImportError:
        raise ExogaitError("the figure needs matplotlib (pip install matplotlib), or give "
                           "--no-figure") from None
    matplotlib.use("Agg")
    import io

    import matplotlib.pyplot as plt

    names = [r["name"] for r in comp.rows]
    n = len(names)
    ncol = min(n, 4)
    nrow = math.ceil(n / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.2 * ncol, 2.6 * nrow), squeeze=False)
    pct = np.linspace(0.0, 100.0, N_POINTS)
    for ax, row in zip(axes.flat, comp.rows, strict=False):
        c = comp.curves[row["name"]]
        for key, color, label in (("simulation", "tab:blue", "simulation"),
                                  ("experiment", "tab:red", "experiment")):
            mean, std = np.array(c[key]["mean"]), np.array(c[key]["std"])
            ax.plot(pct, mean, color=color, label=label)
            ax.fill_between(pct, mean - std, mean + std, color=color, alpha=0.2, lw=0)
        rv = "nan" if not math.isfinite(row["r"]) else f"{row['r']:.3f}"
        ax.set_title(f"{row['name']}  R = {rv}", fontsize=10)
        ax.set_xlabel("gait cycle (%)")
        ax.set_ylabel("activation / norm. EMG" if row["kind"] == "muscle" else "angle (deg)")
        ax.set_xlim(0, 100)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def write_comparison(comp: Comparison, out_dir: str | Path, figure: bool = True) -> list[Path]:
    """Write ``comparison.csv``, ``comparison.json`` and (``figure``) ``comparison.png``.

    Each file is written atomically; ``out_dir`` is created if missing.
    """
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ExogaitError(f"{out}: exists and is not a directory")
    png = figure_png(comp) if figure else None
    paths = [atomic_write_text(out / "comparison.csv", table_csv(comp)),
             atomic_write_text(out / "comparison.json",
                               json.dumps(comp.as_dict(), indent=1) + "\n")]
    if png is not None:
        paths.append(atomic_write_bytes(out / "comparison.png", png))
    return paths
