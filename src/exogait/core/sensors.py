"""Named sensors of a control step, for Python controllers, agents and the Gymnasium env.

:data:`SENSOR_TABLE` documents every key; :func:`observe` (compiled) writes them into a vector
in :func:`sensor_keys` order and :func:`sensor_values` makes the dict.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from exogait.control.reflex import SENSOR_NAMES
from exogait.core.layout import Counter, Grf

LEGS = ("r", "l")

#: every sensor: (key, unit, meaning); ``{s}`` is the leg, ``r`` or ``l``. The reflex sensors
#: (``{s}.l_TA`` .. ``dq_UB``) are those of the current control step, undelayed.
SENSOR_TABLE: tuple[tuple[str, str, str], ...] = (
    ("time_s", "s", "simulated time of this control step"),
    ("{s}.l_TA", "l_opt", "TA fibre length / optimal fibre length"),
    ("{s}.l_HAM", "l_opt", "HAM fibre length / optimal fibre length"),
    ("{s}.l_ILI", "l_opt", "ILI fibre length / optimal fibre length"),
    ("{s}.F_SOL", "F_opt", "SOL tendon force / maximum isometric force"),
    ("{s}.F_GAS", "F_opt", "GAS tendon force / maximum isometric force"),
    ("{s}.F_FEM", "F_opt", "FEM (vasti) tendon force / maximum isometric force"),
    ("{s}.F_GLU", "F_opt", "GLU tendon force / maximum isometric force"),
    ("{s}.F_HAM", "F_opt", "HAM tendon force / maximum isometric force"),
    ("{s}.q_knee", "rad", "knee angle, reference convention (negative = flexion)"),
    ("{s}.dq_knee", "rad/s", "knee angular velocity (positive = extending)"),
    ("{s}.phi_leg", "rad", "leg angle: hip-to-ankle line from the vertical, forward positive"),
    ("{s}.dphi_leg", "rad/s", "leg angular velocity, forward positive"),
    ("{s}.d_COM", "m", "whole-body centre of mass ahead of this leg's ankle (world x)"),
    ("{s}.l_SOL", "l_opt", "SOL fibre length / optimal fibre length"),
    ("{s}.load", "BW", "leg load: |ground force on the foot| / body weight"),
    ("q_UB", "rad", "upper-body (pelvis_tilt) angle, positive = leaning backward"),
    ("dq_UB", "rad/s", "upper-body angular velocity"),
    ("v_COM", "m/s", "forward velocity of the whole-body centre of mass (world x)"),
    ("{s}.hip_angle_rad", "rad", "hip flexion angle (flexion positive)"),
    ("{s}.hip_velocity_rad_s", "rad/s", "hip flexion velocity"),
    ("{s}.exo_angle_rad", "rad", "exoskeleton thigh angle (same convention as the hip)"),
    ("{s}.leg_load_bw", "BW", "|ground force on the foot| / body weight (as {s}.load)"),
    ("{s}.grf_x_N", "N", "ground force on the foot, world x (forward)"),
    ("{s}.grf_y_N", "N", "ground force on the foot, world y (up)"),
    ("{s}.phase", "-", "gait phase 0..4: early stance, late stance, liftoff, swing, landing"),
    ("{s}.gait_cycle_percent", "%", "time since the leg's last heel strike / its last stride "
     "time x 100 (the nominal stride time before one is measured; -1 before the first strike)"),
    ("{s}.heel_strike", "0/1", "1 if the leg struck the ground at this control step"),
)
#: the per-leg sensors after the reflex ones, in :func:`observe` order
_FIRST_EXTRA = [k for k, _, _ in SENSOR_TABLE].index("{s}.hip_angle_rad")
_LEG_EXTRA = tuple(k[4:] for k, _, _ in SENSOR_TABLE[_FIRST_EXTRA:])


def sensor_keys() -> list[str]:
    """Every sensor key, in the order of :func:`observe`'s vector."""
    return (["time_s", *SENSOR_NAMES]
            + [f"{s}.{k}" for s in LEGS for k in _LEG_EXTRA])


N_OBSERVATIONS = 1 + len(SENSOR_NAMES) + len(LEGS) * len(_LEG_EXTRA)


@njit(cache=True, nogil=True, _nrt=False)
def observe(m, d, t, out):
    """Write the sensors of the current control step into ``out`` (sensor_keys order)."""
    P = m.phys
    W = d.work
    out[0] = t
    c = 1
    for i in range(d.sensors.shape[0]):
        out[c] = d.sensors[i]
        c += 1
    n_legs = P.hip_idx.shape[0]
    n_sph = P.sphere_seg.shape[0] // n_legs
    strikes = d.counters[Counter.STRIKES]
    for side in range(n_legs):
        jh = P.hip_idx[side]
        out[c] = d.qpos[jh]
        out[c + 1] = d.qvel[jh]
        out[c + 2] = d.qpos[P.exo_idx[side]]
        out[c + 3] = d.leg_load[side]
        gx = 0.0
        gy = 0.0
        for k in range(n_sph):
            gx += W.grf[side * n_sph + k, Grf.FX]
            gy += W.grf[side * n_sph + k, Grf.FY]
        out[c + 4] = gx
        out[c + 5] = gy
        out[c + 6] = d.phases[side]
        last = d.last_strike[side]
        stride = d.stride_time[side] if d.stride_time[side] > 0.0 else m.exo_stride_time
        out[c + 7] = 100.0 * (t - last) / stride if last >= 0.0 else -1.0
        out[c + 8] = (strikes >> side) & 1
        c += 9
    return c


def sensor_values(m, d, t: float) -> dict[str, float]:
    """The sensors of a control step as a dict (keys: :func:`sensor_keys`)."""
    out = np.zeros(N_OBSERVATIONS)
    observe(m, d, t, out)
    vals = dict(zip(sensor_keys(), out.tolist(), strict=True))
    for s in LEGS:
        vals[f"{s}.phase"] = int(vals[f"{s}.phase"])
        vals[f"{s}.heel_strike"] = int(vals[f"{s}.heel_strike"])
    return vals
