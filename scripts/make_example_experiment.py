"""Build the small example experiment shipped in ``src/exogait/data/example_experiment/``.

The dataset is synthetic and built from KNOWN curves, so that ``exogait compare-experiment``
can be checked end to end against known answers (Pearson R per muscle and per joint).

Method
------
1. **Base curves** ``b`` (one gait cycle, right leg): the 7-cycle averages of the activations
   of TA, SOL, GAS, FEM, HAM and of the hip, knee and ankle angles of a simulated run
   (``--run DIR``), or, without ``--run``, smooth synthetic shapes (periodic bumps). Each is
   made periodic and band-limited: its Fourier series over the cycle is cut after ``--harmonics``
   (6) harmonics, so it can be evaluated at any phase and has no content the 5 Hz envelope
   filter would remove beyond a few per cent (at a 1.1 s stride the 6th harmonic is 5.5 Hz).
2. **Target curves** ``e`` with a chosen Pearson R against ``b``: with ``b^`` the zero-mean,
   unit-norm base over the cycle and ``g^`` a second shape (the base shifted by 40 % of the
   cycle) made zero-mean, orthogonal to ``b^`` and unit-norm,
   ``e = R b^ + sqrt(1 - R^2) g^`` has correlation exactly R with ``b`` (R is invariant to the
   offset and positive scale applied next). EMG envelopes are scaled to a peak amplitude per
   muscle (in microvolts) and shifted to a floor of 5 % of the peak (envelopes are positive);
   angles keep the base's standard deviation and get the base's mean plus a small offset.
   The built-in R stored in the JSON is Pearson's R of the 101-point curves ``b`` and ``e``
   (equal to the chosen R up to the periodic end point).
3. **Strides**: 10 cycles (plus part cycles before and after) of 1.1 s +- 4 % (rounded to
   10 ms so heel strikes fall on samples of both rates); per-cycle phase 0..1 maps each target
   curve onto time; each EMG cycle's envelope is scaled by 1 + 0.05 N(0, 1).
4. **EMG** at 2000 Hz: ``emg(t) = env(t) c(t) + n(t)``, with ``c`` a zero-mean Gaussian carrier
   band-limited to 20-450 Hz (4th-order Butterworth, zero-phase) scaled so that E|c| = 1, and
   ``n`` a 2 uV baseline noise in the same band. Rectifying and low-passing recovers
   ``env * E|c| = env`` up to the filter's smoothing and the carrier's residual fluctuation.
   Values are written as integer microvolts.
5. **Angles** at 100 Hz: ``e(phase(t))`` plus 0.3 deg white noise, with a ``heel_strike`` 0/1
   column marking each heel strike and a ``time`` column (s). ``emg.csv`` has no time column
   (its time is sample index / 2000 Hz, both files start at t = 0).

Expected recovery: the pipeline's R (processed 7-cycle EMG average vs base, angle average vs
base) equals the built-in R within about 0.035. Two effects, measured with this script: the
5 Hz zero-phase low-pass (effectively 4th order, gain 1 / (1 + (f / 5 Hz)^4)) attenuates the
4th-6th harmonics of a 1.1 s stride by 5-35 %, which alone moves R by <= 0.02; the rectified
carrier's residual fluctuation after the low-pass (a few per cent of the envelope, averaged
over 7 cycles) moves R by a random amount of standard deviation about 0.015 (seeds 1-5:
|change| <= 0.035). Angles are not filtered: their R is recovered within 0.002. The test
uses 0.05 (about 3 standard deviations).

Usage::

    python scripts/make_example_experiment.py [--run RUN_DIR] [--out DIR] [--seed 1]

writes ``emg.csv``, ``angles.csv`` and ``truth.json`` (built-in R values, base and target
curves, heel-strike times, method parameters) into ``--out`` (default the shipped folder) and
prints the R values that the pipeline recovers from the written files.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.signal import butter, sosfiltfilt

from exogait.interop._io import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "src/exogait/data/example_experiment"
MUSCLES = ("TA", "SOL", "GAS", "FEM", "HAM")
JOINTS = ("hip", "knee", "ankle")
#: chosen Pearson R of the target (experimental) curve with the base (simulated) curve
CHOSEN_R = {"TA": 0.35, "SOL": 0.85, "GAS": 0.75, "FEM": 0.65, "HAM": 0.70,
            "hip": 0.95, "knee": 0.80, "ankle": 0.60}
#: EMG envelope peak, microvolts
EMG_PEAK_UV = {"TA": 180.0, "SOL": 250.0, "GAS": 220.0, "FEM": 150.0, "HAM": 120.0}
ANGLE_OFFSET_DEG = {"hip": 3.0, "knee": -2.0, "ankle": 1.5}
EMG_RATE = 2000.0
ANGLES_RATE = 100.0
N_CYCLES = 10
STRIDE_S = 1.1
STRIDE_JITTER = 0.04
FIRST_STRIKE_S = 0.5
SHIFT = 0.4
N_POINTS = 101


def fourier_coefficients(curve101: np.ndarray, harmonics: int) -> np.ndarray:
    """Complex Fourier coefficients 0..harmonics of a cycle curve (101 points, 0-100 %).

    The last point (100 %) is dropped and the 100 remaining samples are taken as one period.
    """
    c = np.fft.rfft(np.asarray(curve101, dtype=float)[:-1]) / (N_POINTS - 1)
    return c[:harmonics + 1]


def fourier_eval(coef: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Evaluate a real Fourier series with coefficients ``coef`` at cycle phases (0..1)."""
    k = np.arange(len(coef))
    z = np.exp(2j * np.pi * np.outer(np.asarray(phase) % 1.0, k))
    w = np.where(k == 0, 1.0, 2.0)
    return (z * (w * coef)).real.sum(axis=1)


def synthetic_base() -> dict[str, np.ndarray]:
    """Smooth periodic base curves (101 points) used when no run is given."""
    ph = np.linspace(0.0, 1.0, N_POINTS)

    def bump(centre, width, height):
        return height * np.exp((np.cos(2 * np.pi * (ph - centre)) - 1.0) / width ** 2)

    return {
        "TA": 0.05 + bump(0.05, 0.35, 0.30) + bump(0.70, 0.30, 0.25),
        "SOL": 0.05 + bump(0.45, 0.35, 0.60),
        "GAS": 0.04 + bump(0.47, 0.30, 0.45),
        "FEM": 0.03 + bump(0.10, 0.30, 0.40) + bump(0.95, 0.25, 0.10),
        "HAM": 0.03 + bump(0.92, 0.30, 0.35) + bump(0.05, 0.25, 0.15),
        "hip": 10.0 + 20.0 * np.cos(2 * np.pi * (ph - 0.88)),
        "knee": 5.0 + bump(0.15, 0.3, 15.0) + bump(0.72, 0.3, 55.0),
        "ankle": bump(0.45, 0.4, 12.0) - bump(0.65, 0.2, 20.0) + 2.0,
    }


def run_base(run_dir: Path) -> dict[str, np.ndarray]:
    """7-cycle averages of a run's right-leg activations and angles (101 points)."""
    from exogait.analysis.gait import normalise_cycle, read_timeseries
    from exogait.interop.experiment import simulated_cycles

    table = read_timeseries(run_dir / "timeseries.csv")
    cyc = simulated_cycles(table, "r", 7, run_dir)
    cols = {m: f"r_{m}_activation" for m in MUSCLES} | {j: f"r_{j}_angle_deg" for j in JOINTS}
    return {k: np.mean([normalise_cycle(table[c], a, b) for a, b in cyc], axis=0)
            for k, c in cols.items()}


def mixed_curve(base: np.ndarray, r: float) -> np.ndarray:
    """Zero-mean unit-std curve (100 periodic samples) with Pearson R = ``r`` against ``base``."""
    b = base - base.mean()
    b /= np.linalg.norm(b)
    g = np.roll(base, int(round(SHIFT * len(base))))
    g = g - g.mean()
    g -= np.dot(g, b) * b
    g /= np.linalg.norm(g)
    e = r * b + math.sqrt(1.0 - r * r) * g
    return e / e.std()


def pearson(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's correlation coefficient."""
    return float(np.corrcoef(a, b)[0, 1])


def build(base101: dict[str, np.ndarray], harmonics: int, seed: int) -> dict:
    """All curves, strides and signals of the dataset (see the module docstring)."""
    rng = np.random.default_rng(seed)
    ph100 = np.arange(N_POINTS - 1) / (N_POINTS - 1)
    ph101 = np.linspace(0.0, 1.0, N_POINTS)
    base_coef, target_coef, base_c, target_c, builtin = {}, {}, {}, {}, {}
    for k, curve in base101.items():
        bc = fourier_coefficients(curve, harmonics)
        b100 = fourier_eval(bc, ph100)
        e100 = mixed_curve(b100, CHOSEN_R[k])
        if k in EMG_PEAK_UV:
            e100 = e100 - e100.min()
            e100 = EMG_PEAK_UV[k] * (0.05 + 0.95 * e100 / e100.max())
        else:
            e100 = b100.mean() + ANGLE_OFFSET_DEG[k] + b100.std() * e100
        ec = np.fft.rfft(e100)[:harmonics + 1] / len(e100)  # e is band-limited by construction
        base_coef[k], target_coef[k] = bc, ec
        base_c[k], target_c[k] = fourier_eval(bc, ph101), fourier_eval(ec, ph101)
        builtin[k] = pearson(base_c[k], target_c[k])
    strides = np.round(STRIDE_S * (1.0 + STRIDE_JITTER * rng.uniform(-1, 1, N_CYCLES)), 2)
    strikes = np.round(FIRST_STRIKE_S + np.concatenate([[0.0], np.cumsum(strides)]), 2)
    duration = float(strikes[-1] + FIRST_STRIKE_S)

    def phase_of(t):
        """Cycle phase (0..1) and cycle index (-1 before the first strike) at times t."""
        i = np.clip(np.searchsorted(strikes, t, side="right") - 1, -1, len(strikes) - 1)
        j = np.clip(i, 0, len(strikes) - 2)
        t0, dur = strikes[j], strikes[j + 1] - strikes[j]
        return ((t - t0) / dur) % 1.0, i

    # EMG
    n_emg = int(round(duration * EMG_RATE))
    t_emg = np.arange(n_emg) / EMG_RATE
    ph, cyc = phase_of(t_emg)
    gains = 1.0 + 0.05 * rng.standard_normal(len(strikes) + 1)
    band = butter(4, [20.0, 450.0], btype="bandpass", fs=EMG_RATE, output="sos")
    emg = {}
    for m in MUSCLES:
        carrier = sosfiltfilt(band, rng.standard_normal(n_emg))
        carrier *= math.sqrt(math.pi / 2.0) / carrier.std()  # Gaussian: E|c| = std sqrt(2/pi)
        noise = sosfiltfilt(band, rng.standard_normal(n_emg))
        noise *= 2.0 / noise.std()
        env = fourier_eval(target_coef[m], ph) * gains[cyc + 1]
        emg[m] = np.round(env * carrier + noise).astype(int)
    # angles
    n_ang = int(round(duration * ANGLES_RATE))
    t_ang = np.arange(n_ang) / ANGLES_RATE
    ph_a, _ = phase_of(t_ang)
    angles = {j: fourier_eval(target_coef[j], ph_a) + 0.3 * rng.standard_normal(n_ang)
              for j in JOINTS}
    hs = np.zeros(n_ang, dtype=int)
    hs[np.round(strikes * ANGLES_RATE).astype(int)] = 1
    return {"t_ang": t_ang, "angles": angles, "heel_strike": hs, "emg": emg,
            "strikes": strikes, "strides": strides, "duration": duration,
            "base": base_c, "target": target_c, "builtin": builtin}


def write(ds: dict, out: Path, harmonics: int, seed: int, source: str) -> None:
    """Write ``emg.csv``, ``angles.csv`` and ``truth.json`` into ``out``."""
    cols = [f"r_{m}" for m in MUSCLES]
    lines = [",".join(cols)]
    data = np.column_stack([ds["emg"][m] for m in MUSCLES])
    lines += [",".join(str(v) for v in row) for row in data]
    atomic_write_text(out / "emg.csv", "\n".join(lines) + "\n")
    lines = ["time,r_hip,r_knee,r_ankle,heel_strike"]
    for i, t in enumerate(ds["t_ang"]):
        lines.append(f"{t:.2f}," + ",".join(f"{ds['angles'][j][i]:.3f}" for j in JOINTS)
                     + f",{ds['heel_strike'][i]}")
    atomic_write_text(out / "angles.csv", "\n".join(lines) + "\n")
    truth = {
        "description": "Synthetic example experiment built from known curves "
                       "(scripts/make_example_experiment.py; method in its docstring).",
        "leg": "r",
        "emg_file": "emg.csv", "emg_rate_hz": EMG_RATE, "emg_unit": "microvolt",
        "angles_file": "angles.csv", "angles_rate_hz": ANGLES_RATE, "angle_unit": "deg",
        "events_column": "heel_strike",
        "duration_s": ds["duration"], "heel_strikes_s": ds["strikes"].tolist(),
        "base_source": source, "harmonics": harmonics, "seed": seed,
        "chosen_r": CHOSEN_R,
        "builtin_r": {k: round(v, 6) for k, v in ds["builtin"].items()},
        "recovery_tolerance": 0.05,
        "base_curves": {k: np.round(v, 6).tolist() for k, v in ds["base"].items()},
        "target_curves": {k: np.round(v, 6).tolist() for k, v in ds["target"].items()},
    }
    atomic_write_text(out / "truth.json", json.dumps(truth, indent=1) + "\n")


def recovered_r(out: Path) -> dict[str, float]:
    """Pearson R recovered by the pipeline: processed example files vs the base curves."""
    from exogait.interop.experiment import (
        process_emg,
        read_recording,
        regular_cycles,
        resample_cycles,
    )

    truth = json.loads((out / "truth.json").read_text())
    emg = read_recording(out / "emg.csv", "emg")
    ang = read_recording(out / "angles.csv", "angles")
    strikes = ang.time[ang.table["heel_strike"] > 0.5]
    cycles = regular_cycles(strikes)[0][-7:]
    res = {}
    for m in MUSCLES:
        env = process_emg(emg.channels[m], emg.rate)
        cur = resample_cycles(emg.time, env, cycles).mean(axis=0)
        res[m] = pearson(cur, truth["base_curves"][m])
    for j in JOINTS:
        cur = resample_cycles(ang.time, ang.channels[j], cycles).mean(axis=0)
        res[j] = pearson(cur, truth["base_curves"][j])
    return res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", type=Path, default=None,
                    help="exogait results directory whose cycle averages are the base curves")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--harmonics", type=int, default=6)
    args = ap.parse_args()
    if args.run is not None:
        base = run_base(args.run)
        source = f"7-cycle average of the right leg of an exogait run ({args.run.name})"
    else:
        base = synthetic_base()
        source = "synthetic periodic bumps (make_example_experiment.synthetic_base)"
    ds = build(base, args.harmonics, args.seed)
    write(ds, args.out, args.harmonics, args.seed, source)
    rec = recovered_r(args.out)
    size = sum(f.stat().st_size for f in args.out.iterdir() if f.is_file())
    print(f"wrote {args.out} ({size / 1e6:.2f} MB, {ds['duration']:.2f} s, "
          f"{len(ds['strikes']) - 1} cycles)")
    print(f"{'':6s} {'chosen':>7s} {'built-in':>9s} {'recovered':>10s}")
    for k in CHOSEN_R:
        print(f"{k:6s} {CHOSEN_R[k]:7.3f} {ds['builtin'][k]:9.4f} {rec[k]:10.4f}")


if __name__ == "__main__":
    main()
