"""Acceptance criteria of a walking gait (issue: shipped parameter sets).

Over the full simulated time a walking result must:

* not fall (nor stall, see :mod:`exogait.core.step`);
* keep the mean COM speed after the first 2 s within +-0.05 m/s of the target;
* keep the knee inside its limits: clinical knee flexion within [lower, upper] of the model's
  passive limits (5 and 120 deg for H0914), with a tolerance of ``KNEE_TOLERANCE_DEG`` for the
  soft limit spring (2 N m/deg) being pressed;
* keep the ankle inside [-60, 60] deg (Table S3, decisions.md D4);
* keep the summed normal GRF of each leg under 1096.4 N (Table S3) outside brief transients:
  an exceedance may last at most ``GRF_MAX_TRANSIENT_S`` (heel-strike impact peaks) and all
  exceedances together at most ``GRF_MAX_FRACTION`` of the time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

KNEE_TOLERANCE_DEG = 5.0
GRF_THRESHOLD_N = 1096.4
GRF_MAX_TRANSIENT_S = 0.03
GRF_MAX_FRACTION = 0.03
SPEED_TOLERANCE = 0.05
SETTLE_S = 2.0


@dataclass
class CriteriaReport:
    """Each criterion's measured value and verdict."""

    checks: dict[str, tuple[bool, str]]

    @property
    def ok(self) -> bool:
        return all(v[0] for v in self.checks.values())

    def failures(self) -> list[str]:
        return [f"{k}: {v[1]}" for k, v in self.checks.items() if not v[0]]


def _runs(mask: np.ndarray) -> list[int]:
    """Lengths of the runs of True in a boolean array."""
    out, n = [], 0
    for m in mask:
        if m:
            n += 1
        elif n:
            out.append(n)
            n = 0
    if n:
        out.append(n)
    return out


def walked(summary: dict, duration: float) -> bool:
    """Whether a run (its ``summary.json``) walked ``duration`` s: it neither fell nor stopped
    early."""
    return not summary["fell"] and summary["simulated_time_s"] >= duration - 1e-9


def check_walking(table: dict[str, np.ndarray], summary: dict, target_speed: float,
                  knee_limits_deg: tuple[float, float] = (5.0, 120.0),
                  duration: float = 10.0) -> CriteriaReport:
    """Evaluate the walking criteria on a simulation's time series and summary."""
    t = table["time_s"]
    dt = float(np.median(np.diff(t)))
    checks: dict[str, tuple[bool, str]] = {}
    done = walked(summary, duration)
    checks["no fall"] = (done, summary["stop_reason"] + f" at {summary['simulated_time_s']} s")
    after = t >= SETTLE_S
    x = table["com_x_m"][after]
    speed = float((x[-1] - x[0]) / (t[after][-1] - t[after][0])) if after.sum() > 1 else 0.0
    checks["speed"] = (abs(speed - target_speed) <= SPEED_TOLERANCE,
                       f"mean COM speed after {SETTLE_S:g} s {speed:.3f} m/s "
                       f"(target {target_speed:.2f} +- {SPEED_TOLERANCE})")
    lo, hi = knee_limits_deg
    for s in ("r", "l"):
        k = table[f"{s}_knee_angle_deg"]
        checks[f"{s} knee"] = (bool(k.min() >= lo - KNEE_TOLERANCE_DEG
                                    and k.max() <= hi + KNEE_TOLERANCE_DEG),
                               f"knee flexion {k.min():.1f}..{k.max():.1f} deg "
                               f"(limits {lo:g}..{hi:g} +- {KNEE_TOLERANCE_DEG:g})")
        a = table[f"{s}_ankle_angle_deg"]
        checks[f"{s} ankle"] = (bool(a.min() >= -60.0 and a.max() <= 60.0),
                                f"ankle {a.min():.1f}..{a.max():.1f} deg (limits -60..60)")
        f = table[f"{s}_heel_grf_normal_N"] + table[f"{s}_toe_grf_normal_N"]
        over = f > GRF_THRESHOLD_N
        runs = _runs(over)
        longest = max(runs) * dt if runs else 0.0
        frac = float(over.mean())
        checks[f"{s} GRF"] = (longest <= GRF_MAX_TRANSIENT_S + 1e-9 and frac <= GRF_MAX_FRACTION,
                              f"max {f.max():.0f} N; longest exceedance {longest * 1e3:.0f} ms, "
                              f"{100 * frac:.1f} % of the time (allowed "
                              f"{GRF_MAX_TRANSIENT_S * 1e3:.0f} ms, "
                              f"{100 * GRF_MAX_FRACTION:.0f} %)")
    return CriteriaReport(checks)
