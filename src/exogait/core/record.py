"""The time-series recorder: its columns from one table, one row per control step.

:func:`column_names` generates the names from :data:`BODY_COLUMNS`, :data:`LEG_COLUMNS`,
:data:`SPHERE_COLUMNS`, :data:`LEG_TOTAL_COLUMNS` and :data:`MUSCLE_COLUMNS` in the order
:func:`record_row` writes them; the step checks the width it wrote against the buffer's, and
a test checks it against :func:`column_names`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from exogait.core.layout import Com, Grf, MusOut
from exogait.dynamics.system import IA, IQ, IV
from exogait.model.loader import MUSCLES, SIDES, SPHERES

#: whole-body columns
BODY_COLUMNS = ("time_s", "com_x_m", "com_y_m", "com_vx_m_s", "com_vy_m_s",
                "upper_body_x_m", "upper_body_y_m", "upper_body_lean_deg",
                "upper_body_lean_velocity_deg_s", "perturbation_force_N")
#: per leg, first the three joints (clinical signs: flexion, knee flexion, dorsiflexion +)
JOINTS = ("hip", "knee", "ankle")
JOINT_COLUMNS = ("angle_deg", "velocity_deg_s", "torque_Nm")
LEG_COLUMNS = ("knee_limit_torque_Nm", "exo_angle_deg", "exo_deflection_deg",
               "exo_cable_force_N", "exo_assist_torque_Nm", "exo_interaction_torque_Nm",
               "phase", "leg_load_bw")
SPHERE_COLUMNS = ("grf_normal_N", "grf_friction_N", "clearance_m")
LEG_TOTAL_COLUMNS = ("grf_x_N", "grf_y_N")
MUSCLE_COLUMNS = ("excitation", "activation", "fiber_length_m", "fiber_velocity_m_s",
                  "mtu_length_m", "force_N", "metabolic_rate_W", "activation_heat_W",
                  "maintenance_heat_W", "shortening_heat_W", "work_rate_W")


def column_names(model=None) -> list[str]:
    """Names of the time-series columns, in the order :func:`record_row` writes them.

    With a model that has torque actuators, a ``<name>_torque_Nm`` column for each follows.
    """
    cols = list(BODY_COLUMNS)
    for s in SIDES:
        for j in JOINTS:
            cols += [f"{s}_{j}_{c}" for c in JOINT_COLUMNS]
        cols += [f"{s}_{c}" for c in LEG_COLUMNS]
        for sph in SPHERES:
            cols += [f"{s}_{sph}_{c}" for c in SPHERE_COLUMNS]
        cols += [f"{s}_{c}" for c in LEG_TOTAL_COLUMNS]
    for s in SIDES:
        for mu in MUSCLES:
            cols += [f"{s}_{mu}_{c}" for c in MUSCLE_COLUMNS]
    if model is not None:
        cols += [f"{name}_torque_Nm" for name in model.actuator_names]
    return cols


@njit(cache=True, nogil=True, _nrt=False)
def record_row(m, d, t, row):
    """Write one row of outputs at time t; returns the number of columns written."""
    P = m.phys
    W = d.work
    y = d.y
    deg = 180.0 / np.pi
    c = 0
    row[c] = t
    row[c + 1] = d.com[Com.X]
    row[c + 2] = d.com[Com.Y]
    row[c + 3] = d.com[Com.VX]
    row[c + 4] = d.com[Com.VY]
    c += 5
    row[c] = y[IQ + 0]
    row[c + 1] = y[IQ + 1]
    row[c + 2] = -y[IQ + 2] * deg  # forward lean positive
    row[c + 3] = -y[IV + 2] * deg
    # the push along the walking direction (world x, y back to the plane's tangent)
    row[c + 4] = np.cos(m.slope) * d.pelvis_force[0] + np.sin(m.slope) * d.pelvis_force[1]
    c += 5
    n_sph_leg = P.sphere_seg.shape[0] // P.hip_idx.shape[0]
    for side in range(P.hip_idx.shape[0]):
        jh = P.hip_idx[side]
        jk = P.knee_idx[side]
        ja = P.ankle_idx[side]
        je = P.exo_idx[side]
        # clinical convention: hip flexion, knee flexion, ankle dorsiflexion positive
        for j, sgn in ((jh, 1.0), (jk, -1.0), (ja, 1.0)):
            row[c] = sgn * y[IQ + j] * deg
            row[c + 1] = sgn * y[IV + j] * deg
            row[c + 2] = sgn * W.tau_muscle[j]
            c += 3
        row[c] = -W.tau_limit[side]
        row[c + 1] = y[IQ + je] * deg
        row[c + 2] = (y[IQ + je] - y[IQ + jh]) * deg
        row[c + 3] = min(max(d.cable_force[side], 0.0), P.cable_max)
        row[c + 4] = W.tau_cable[side]
        row[c + 5] = W.tau_int[side]
        row[c + 6] = d.phases[side]
        row[c + 7] = d.leg_load[side]
        c += 8
        first = n_sph_leg * side
        gx = W.grf[first, Grf.FX]
        gy = W.grf[first, Grf.FY]
        for k in range(n_sph_leg):
            i = first + k
            row[c] = W.grf[i, Grf.NORMAL]
            row[c + 1] = W.grf[i, Grf.FRICTION]
            row[c + 2] = -W.grf[i, Grf.DEPTH]  # above the plane; negative while pressed in
            if k > 0:
                gx += W.grf[i, Grf.FX]
                gy += W.grf[i, Grf.FY]
            c += 3
        row[c] = gx
        row[c + 1] = gy
        c += 2
    for mu in range(P.f_opt.shape[0]):
        row[c] = d.excitation[mu]
        row[c + 1] = y[IA + mu]
        row[c + 2] = W.mus[mu, MusOut.FIBER_LENGTH]
        row[c + 3] = W.mus[mu, MusOut.NORM_VELOCITY] * P.v_max[mu]
        row[c + 4] = W.lmt[mu]
        row[c + 5] = W.mus[mu, MusOut.TENDON_FORCE]
        row[c + 6] = d.metabolic_rate[mu]
        for k in range(d.metabolic_parts.shape[1]):  # Heat order, as MUSCLE_COLUMNS
            row[c + 7 + k] = d.metabolic_parts[mu, k]
        c += len(MUSCLE_COLUMNS)
    if row.shape[0] > c:  # the actuator columns exist only where the model has actuators
        for k in range(W.tau_act.shape[0]):
            row[c] = W.tau_act[k]
            c += 1
    return c
