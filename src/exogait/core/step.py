"""The simulation step: a fixed pipeline of small compiled kernels.

One control step (``m.dt_control`` = 5 ms) is

1. :func:`sense`: forces at the current state, centre of mass, the reflex sensors (pushed into
   the delay ring buffer) and the leg loads;
2. :func:`gait_phase`: each leg's gait phase (docs/decisions.md D19), heel strikes, stride times;
3. :func:`muscle_controller`: the reflex excitations, eqs. (1)-(8), with the scenario's motor
   noise (:func:`motor_noise`; skipped when external);
4. :func:`exo_controller`: the cable forces (skipped when external), and :func:`perturbation`:
   the scenario's pushes on the pelvis;
5. :func:`measures`: metabolic rates and the accumulated measures, and :func:`range_measures`:
   the objective's per-step range terms;
6. :func:`record_row` (when the data has a recording buffer);
7. the fall and stall checks, then :func:`integrate`: ``m.n_substeps`` integrator substeps
   with excitations and cable forces held.

As MuJoCo's ``mj_step1``/``mj_step2``, :func:`step1` runs stages 1-3 and :func:`step2` stages
4-7, so a Python controller can read the sensors of this control step and write excitations or
cable forces in between; :func:`step` runs both ``n`` times in one compiled call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from exogait.control.phases import (
    EARLY_STANCE,
    EARLY_SWING,
    LANDING,
    LATE_STANCE,
    initial_phase,
    update_phase,
)
from exogait.control.reflex import (
    N_LEG_SENSORS,
    S_D_COM,
    S_DPHI_LEG,
    S_DQ_KNEE,
    S_DQ_UB,
    S_L_SOL,
    S_LOAD,
    S_PHI_LEG,
    S_Q_KNEE,
    S_Q_UB,
    S_V_COM,
    excitations,
    push_sensors,
)
from exogait.core.layout import (
    MAX_COM_HEIGHT_M,
    MAX_COM_SPEED_M_S,
    MID_SWING_WINDOW_M,
    Com,
    Counter,
    ExoControl,
    Grf,
    Heat,
    Integrator,
    Measure,
    MuscleControl,
    MusOut,
    Penalty,
    Quantity,
    Status,
)
from exogait.core.noise import standard_normal
from exogait.core.record import record_row
from exogait.dynamics.skeleton import body_point, body_point_velocity
from exogait.dynamics.system import (
    IA,
    IQ,
    IV,
    activation_rates,
    forces,
    rk4_step,
    semi_implicit_step,
)
from exogait.muscle.metabolics import metabolic_rate

#: sensors that are normalised fibre lengths, then tendon forces (model.sensor_muscles order)
N_LENGTH_SENSORS = 3


@njit(cache=True, nogil=True, _nrt=False)
def com_state(P, W, slope, out):
    """Whole-body centre of mass position/velocity and its height above the plane, into out."""
    mtot = 0.0
    x = 0.0
    y = 0.0
    vx = 0.0
    vy = 0.0
    for s in range(P.mass.shape[0]):
        ms = P.mass[s]
        px, py = body_point(s, P.com[s, 0], P.com[s, 1], W.theta, W.origin)
        qx, qy = body_point_velocity(s, px, py, W.omega, W.origin, W.origin_vel)
        mtot += ms
        x += ms * px
        y += ms * py
        vx += ms * qx
        vy += ms * qy
    x /= mtot
    y /= mtot
    vx /= mtot
    vy /= mtot
    out[Com.X] = x
    out[Com.Y] = y
    out[Com.VX] = vx
    out[Com.VY] = vy
    out[Com.HEIGHT] = -np.sin(slope) * x + np.cos(slope) * y


@njit(cache=True, nogil=True, inline="always")
def _leg_force(P, W, side):
    """Total ground force on one foot (x, y), N."""
    n = P.sphere_seg.shape[0] // P.hip_idx.shape[0]
    first = n * side
    fx = W.grf[first, Grf.FX]
    fy = W.grf[first, Grf.FY]
    for k in range(1, n):
        fx += W.grf[first + k, Grf.FX]
        fy += W.grf[first + k, Grf.FY]
    return fx, fy


@njit(cache=True, nogil=True, _nrt=False)
def sense(m, d):
    """Stage 1: forces, centre of mass, reflex sensors (into the ring buffer), leg loads."""
    P = m.phys
    W = d.work
    y = d.y
    forces(P, W, y, d.controls, m.slope)
    com_state(P, W, m.slope, d.com)
    if d.counters[Counter.STEP] == 0:
        d.measures[Measure.X_COM_START_M] = d.com[Com.X]
        d.measures[Measure.COM_HEIGHT_START_M] = d.com[Com.HEIGHT]
    sens = d.sensors
    for side in range(m.muscle_index.shape[0]):
        o = side * N_LEG_SENSORS
        for k in range(m.sensor_muscles.shape[0]):
            mu = m.muscle_index[side, m.sensor_muscles[k]]
            if k < N_LENGTH_SENSORS:
                sens[o + k] = W.mus[mu, MusOut.FIBER_LENGTH] / P.l_opt[mu]
            else:
                sens[o + k] = W.mus[mu, MusOut.TENDON_FORCE] / P.f_opt[mu]
        sens[o + S_Q_KNEE] = y[IQ + P.knee_idx[side]]
        sens[o + S_DQ_KNEE] = y[IV + P.knee_idx[side]]
        # leg angle: the hip-to-ankle line (the foot's origin is the ankle) from the vertical
        sh = m.thigh_segment[side]
        sf = m.foot_segment[side]
        rx = W.origin[sf, 0] - W.origin[sh, 0]
        ry = W.origin[sh, 1] - W.origin[sf, 1]
        vx = W.origin_vel[sf, 0] - W.origin_vel[sh, 0]
        vy = W.origin_vel[sh, 1] - W.origin_vel[sf, 1]
        sens[o + S_PHI_LEG] = np.arctan2(rx, ry)
        sens[o + S_DPHI_LEG] = (ry * vx - rx * vy) / (rx * rx + ry * ry)
        sens[o + S_D_COM] = d.com[Com.X] - W.origin[sf, 0]
        # the soleus length and the load sit after the leg block's other sensors
        mu = m.muscle_index[side, m.sol_muscle]
        sens[o + S_L_SOL] = W.mus[mu, MusOut.FIBER_LENGTH] / P.l_opt[mu]
        # the leg load before the push, so that a delayed loop can read it (sensor S_LOAD)
        fx, fy = _leg_force(P, W, side)
        d.leg_load[side] = np.sqrt(fx * fx + fy * fy) / m.body_weight
        sens[o + S_LOAD] = d.leg_load[side]
        # the foot ahead of the hip, for the phase machine (not a reflex sensor)
        px, _ = body_point(sf, P.com[sf, 0], P.com[sf, 1], W.theta, W.origin)
        d.foot_offset[side] = px - W.origin[sh, 0]
    sens[S_Q_UB] = y[IQ + 2]
    sens[S_DQ_UB] = y[IV + 2]
    sens[S_V_COM] = d.com[Com.VX]
    d.counters[Counter.HEAD] = push_sensors(d.hist, d.counters[Counter.HEAD], sens)


@njit(cache=True, nogil=True, _nrt=False)
def gait_phase(m, d):
    """Stage 2: gait phase per leg, heel strikes (entering early stance from swing), strides."""
    step = d.counters[Counter.STEP]
    t = step * m.dt_control
    thr = m.load_threshold
    n_legs = d.phases.shape[0]
    for side in range(n_legs):
        d.phases_before[side] = d.phases[side]
    strikes = 0
    for side in range(n_legs):
        o = n_legs - 1 - side
        if step == 0:
            d.phases[side] = initial_phase(d.leg_load[side] > thr, d.leg_load[o] > thr,
                                           d.foot_offset[side], d.foot_offset[o])
        else:
            d.phases[side] = update_phase(d.phases_before[side], d.leg_load[side] > thr,
                                          d.leg_load[o] > thr, d.foot_offset[side],
                                          d.foot_offset[o])
        before = d.phases_before[side]
        if d.phases[side] == EARLY_STANCE and (before == LANDING or before == EARLY_SWING):
            strikes |= 1 << side
            if d.last_strike[side] >= 0.0:
                d.stride_time[side] = t - d.last_strike[side]
            d.last_strike[side] = t
    d.counters[Counter.STRIKES] = strikes


@njit(cache=True, nogil=True, _nrt=False)
def muscle_controller(m, d):
    """Stage 3: reflex excitations from the (delayed) sensors; external: left as written."""
    if m.muscle_control == MuscleControl.REFLEX:
        excitations(d.reflex_params, d.phases, d.hist, d.counters[Counter.HEAD], m.delay_steps,
                    d.excitation, m.reflex_variant, m.stance_trunk_reference, m.fem_switch)
        if m.noise_sd > 0.0 or m.noise_cv > 0.0:
            motor_noise(m, d)


@njit(cache=True, nogil=True, _nrt=False)
def motor_noise(m, d):
    """Stage 3b: the scenario's seeded motor noise on each reflex excitation, kept in [0, 1].

    ``u + (noise_sd + noise_cv u) n`` with ``n`` the standard normal number of (seed, control
    step, muscle) (:mod:`exogait.core.noise`): additive and signal-dependent noise (Harris &
    Wolpert 1998), redrawn every control step.
    """
    step = d.counters[Counter.STEP]
    for mu in range(d.excitation.shape[0]):
        u = d.excitation[mu]
        u += (m.noise_sd + m.noise_cv * u) * standard_normal(m.noise_seed, step, mu)
        d.excitation[mu] = min(max(u, 0.0), 1.0)


@njit(cache=True, nogil=True, inline="always")
def _smoothstep(x):
    return x * x * (3.0 - 2.0 * x)


@njit(cache=True, nogil=True, _nrt=False)
def spline_torque(m, pct):
    """The 4-parameter hip torque profile at ``pct`` % of the gait cycle (N m, + extension).

    Zero until ``peak_time - rise_time``, a cubic rise with zero slope at both ends to
    ``peak_torque`` at ``peak_time``, a cubic fall to zero at ``peak_time + fall_time`` (the
    nodes of Zhang et al. 2017's spline; an onset before heel strike wraps into the previous
    cycle).
    """
    for p in (pct, pct - 100.0):
        start = m.exo_peak_time - m.exo_rise_time
        end = m.exo_peak_time + m.exo_fall_time
        if start <= p < m.exo_peak_time:
            return m.exo_peak_torque * _smoothstep((p - start) / m.exo_rise_time)
        if m.exo_peak_time <= p <= end:
            return m.exo_peak_torque * _smoothstep((end - p) / m.exo_fall_time)
    return 0.0


@njit(cache=True, nogil=True, _nrt=False)
def exo_controller(m, d):
    """Stage 4: the built-in controllers' cable forces (and hip actuator torques).

    * profile: sin^2 over [onset, onset + duration] % cycle, peak_force N;
    * spline: :func:`spline_torque`; extension through the cable (force = torque / the cable's
      moment arm at this state), flexion through the torque actuators on the exo thighs;
    * muscle: gain x {activation(t - delay) - threshold}_+ of a muscle of the same leg.
    """
    if m.exo_control == ExoControl.EXTERNAL:
        return
    t = d.counters[Counter.STEP] * m.dt_control
    W = d.work
    n_legs = d.cable_force.shape[0]
    if m.exo_control == ExoControl.MUSCLE:
        n = d.activation_hist.shape[0]
        row = d.counters[Counter.STEP] % n
        for side in range(n_legs):
            d.activation_hist[row, side] = d.y[IA + m.muscle_index[side, m.exo_muscle]]
    for side in range(n_legs):
        f = 0.0
        stride = d.stride_time[side] if d.stride_time[side] > 0.0 else m.exo_stride_time
        started = d.last_strike[side] >= 0.0
        pct = 100.0 * (t - d.last_strike[side]) / stride
        if m.exo_control == ExoControl.PROFILE and started:
            x = (pct - m.exo_onset) / m.exo_duration
            if 0.0 <= x <= 1.0:
                f = m.exo_peak_force * np.sin(np.pi * x) ** 2
        elif m.exo_control == ExoControl.SPLINE:
            tau = spline_torque(m, pct) if started else 0.0
            if tau > 0.0:
                arm = W.cable_arm[side] if W.cable_arm[side] > 1e-3 else 1e-3
                f = tau / arm
            k = m.hip_actuator[side]
            if k >= 0:
                d.actuator_torque[k] = -tau if tau < 0.0 else 0.0  # flexion is + q_exo
        elif m.exo_control == ExoControl.MUSCLE:
            n = d.activation_hist.shape[0]
            row = (d.counters[Counter.STEP] - m.exo_delay_steps) % n
            a = d.activation_hist[row, side] if d.counters[Counter.STEP] >= m.exo_delay_steps \
                else 0.0
            if a > m.exo_threshold:
                f = m.exo_gain * (a - m.exo_threshold)
        d.cable_force[side] = f


@njit(cache=True, nogil=True, _nrt=False)
def device_limits(m, d):
    """Stage 4a: each command limited to the device's force (torque) and rate limits (only for
    a model with a rate limit: the step skips it otherwise)."""
    P = m.phys
    n_legs = d.cable_force.shape[0]
    if m.cable_rate_max < np.inf:
        step = m.cable_rate_max * m.dt_control
        for side in range(n_legs):
            f = min(max(d.cable_force[side], 0.0), P.cable_max)
            prev = d.controls_applied[side]
            f = min(max(f, prev - step), prev + step)
            d.cable_force[side] = f
    for k in range(d.actuator_torque.shape[0]):
        if m.actuator_rate_max[k] < np.inf:
            tau = min(max(d.actuator_torque[k], -P.act_max[k]), P.act_max[k])
            prev = d.controls_applied[n_legs + k]
            step = m.actuator_rate_max[k] * m.dt_control
            d.actuator_torque[k] = min(max(tau, prev - step), prev + step)
    for i in range(n_legs + d.actuator_torque.shape[0]):
        d.controls_applied[i] = d.controls[i]


@njit(cache=True, nogil=True, _nrt=False)
def perturbation(m, d):
    """Stage 4b: the pelvis push of the scenario's ``[[perturbation]]`` tables at this step.

    The force acts along the walking direction (the ground plane's tangent), forward positive,
    over [time, time + duration), held over each control step as the controls are.
    """
    t = d.counters[Counter.STEP] * m.dt_control
    f = 0.0
    for k in range(m.perturbation_time.shape[0]):
        if m.perturbation_time[k] <= t < m.perturbation_time[k] + m.perturbation_duration[k]:
            f += m.perturbation_force[k]
    W = d.work
    fx = f * np.cos(m.slope)
    fy = f * np.sin(m.slope)
    # forces() ran with the previous push: swap its generalised force for this one
    W.rhs[IQ + 0] += fx - d.pelvis_force[0]
    W.rhs[IQ + 1] += fy - d.pelvis_force[1]
    d.pelvis_force[0] = fx
    d.pelvis_force[1] = fy


@njit(cache=True, nogil=True, _nrt=False)
def _apply_controls(m, d):
    """The device commands may have changed: refresh their generalised forces, and a'."""
    P = m.phys
    W = d.work
    for side in range(d.cable_force.shape[0]):
        je = P.exo_idx[side]
        f = min(max(d.cable_force[side], 0.0), P.cable_max)
        new = -f * W.cable_arm[side]
        W.rhs[je] += new - W.tau_cable[side]
        W.tau_cable[side] = new
    for k in range(P.act_coord.shape[0]):
        new = min(max(d.actuator_torque[k], -P.act_max[k]), P.act_max[k])
        W.rhs[P.act_coord[k]] += new - W.tau_act[k]
        W.tau_act[k] = new
    activation_rates(P, W, d.y, d.excitation)


@njit(cache=True, nogil=True, _nrt=False)
def measures(m, d):
    """Stage 5: per-muscle metabolic rate and the accumulated measures of eqs. (36)-(39)."""
    P = m.phys
    W = d.work
    y = d.y
    emet = 0.0
    for mu in range(P.f_opt.shape[0]):
        A, M, S, Wk = metabolic_rate(P.muscle_mass[mu], P.slow_twitch[mu], d.excitation[mu],
                                     y[IA + mu], W.mus[mu, MusOut.FIBER_LENGTH] / P.l_opt[mu],
                                     W.mus[mu, MusOut.NORM_VELOCITY] * P.v_max[mu],
                                     W.mus[mu, MusOut.FIBER_FORCE], W.mus[mu, MusOut.CE_FORCE])
        d.metabolic_rate[mu] = A + M + S + Wk
        d.metabolic_parts[mu, Heat.ACTIVATION] = A
        d.metabolic_parts[mu, Heat.MAINTENANCE] = M
        d.metabolic_parts[mu, Heat.SHORTENING] = S
        d.metabolic_parts[mu, Heat.WORK] = Wk
        emet += d.metabolic_rate[mu]
    acc = d.measures
    acc[Measure.STEPS] += 1.0
    acc[Measure.METABOLIC_ENERGY_J] += emet * m.dt_control
    dv = d.com[Com.VX] - m.target_speed
    acc[Measure.VEL_SQ_SUM] += dv * dv
    n = P.sphere_seg.shape[0] // P.hip_idx.shape[0]
    for side in range(P.hip_idx.shape[0]):
        qa = y[IQ + P.ankle_idx[side]]
        if qa > m.ankle_limits[1]:
            acc[Measure.ANKLE_EXCESS_SUM_RAD] += qa - m.ankle_limits[1]
        if qa < m.ankle_limits[0]:
            acc[Measure.ANKLE_EXCESS_SUM_RAD] += m.ankle_limits[0] - qa
        tl = abs(W.tau_limit[side])
        if tl > m.knee_free:
            acc[Measure.KNEE_LIMIT_EXCESS_SUM_NM] += tl - m.knee_free
        fn = W.grf[n * side, Grf.NORMAL]
        for k in range(1, n):
            fn += W.grf[n * side + k, Grf.NORMAL]
        if fn > m.grf_threshold:
            acc[Measure.GRF_EXCESS_SUM_BW] += (fn - m.grf_threshold) / m.body_weight


@njit(cache=True, nogil=True, inline="always")
def _excess(x, lo, hi, penalty):
    e = 0.0
    if x > hi:
        e = x - hi
    elif x < lo:
        e = lo - x
    return e * e if penalty == Penalty.SQUARED else e


@njit(cache=True, nogil=True, _nrt=False)
def _foot_normal_force(W, side, n_sph):
    """Normal ground force on one foot (N): the sum over its contact spheres."""
    f = 0.0
    for j in range(n_sph):
        f += W.grf[side * n_sph + j, Grf.NORMAL]
    return f


@njit(cache=True, nogil=True, _nrt=False)
def range_measures(m, d):
    """Stage 5b: each range measure adds the excess of its quantity beyond its range."""
    P = m.phys
    W = d.work
    y = d.y
    t = d.counters[Counter.STEP] * m.dt_control
    n_legs = P.hip_idx.shape[0]
    n_sph = P.sphere_seg.shape[0] // n_legs
    ax = (y[IV + 0] - d.pelvis_velocity_before[0]) / m.dt_control
    ay = (y[IV + 1] - d.pelvis_velocity_before[1]) / m.dt_control
    rate_measured = False  # keep the previous foot forces only when a rate needs them
    for k in range(m.range_quantity.shape[0]):
        q = m.range_quantity[k]
        rate_measured = rate_measured or q == Quantity.GRF_RATE
        if t < m.range_start[k]:
            continue
        lo = m.range_lower[k]
        hi = m.range_upper[k]
        pen = m.range_penalty[k]
        acc = 0.0
        if q == Quantity.TRUNK_LEAN:
            acc = _excess(-y[IQ + 2], lo, hi, pen)
        elif q == Quantity.TRUNK_LEAN_VELOCITY:
            acc = _excess(-y[IV + 2], lo, hi, pen)
        elif q == Quantity.SPEED_ERROR:
            acc = _excess(d.com[Com.VX] - m.target_speed, lo, hi, pen)
        elif q == Quantity.PELVIS_ACCELERATION:
            if d.counters[Counter.STEP] > 0:
                acc = _excess(np.sqrt(ax * ax + ay * ay), lo, hi, pen)
        elif q == Quantity.MAX_ACTIVATION:
            amax = 0.0
            for mu in range(P.f_opt.shape[0]):
                amax = max(amax, y[IA + mu])
            acc = _excess(amax, lo, hi, pen)
        elif q == Quantity.ACTIVATION_SQUARED:
            a2 = 0.0
            for mu in range(P.f_opt.shape[0]):
                a2 += y[IA + mu] * y[IA + mu]
            acc = _excess(a2 / P.f_opt.shape[0], lo, hi, pen)
        else:
            for side in range(n_legs):
                if q == Quantity.HIP_FLEXION:
                    x = y[IQ + P.hip_idx[side]]
                elif q == Quantity.KNEE_FLEXION:
                    x = -y[IQ + P.knee_idx[side]]
                elif q == Quantity.STANCE_KNEE_FLEXION:
                    # the weight-bearing knee only: liftoff's knee flexes to swing, as a person's
                    if d.phases[side] != EARLY_STANCE and d.phases[side] != LATE_STANCE:
                        continue
                    x = -y[IQ + P.knee_idx[side]]
                elif q == Quantity.ANKLE_ANGLE:
                    x = y[IQ + P.ankle_idx[side]]
                elif q == Quantity.GRF_NORMAL:
                    x = _foot_normal_force(W, side, n_sph) / m.body_weight
                elif q == Quantity.GRF_RATE:
                    if d.counters[Counter.STEP] == 0:
                        continue
                    x = abs(_foot_normal_force(W, side, n_sph) / m.body_weight
                            - d.grf_normal_before[side]) / m.dt_control
                elif q == Quantity.SWING_CLEARANCE:
                    # the swinging foot as it passes the other one: where a trip happens
                    if d.phases[side] < EARLY_SWING or abs(
                            d.foot_offset[side] - d.foot_offset[n_legs - 1 - side]
                    ) > MID_SWING_WINDOW_M:
                        continue
                    x = -W.grf[side * n_sph, Grf.DEPTH]
                    for j in range(1, n_sph):
                        x = min(x, -W.grf[side * n_sph + j, Grf.DEPTH])
                elif q == Quantity.STRIDE_TIME:
                    if d.stride_time[side] <= 0.0:
                        continue  # no stride measured yet
                    x = d.stride_time[side]
                else:  # KNEE_LIMIT_TORQUE
                    x = abs(W.tau_limit[side])
                acc += _excess(x, lo, hi, pen)
        d.range_sums[k] += acc
        d.range_steps[k] += 1.0
    d.pelvis_velocity_before[0] = y[IV + 0]
    d.pelvis_velocity_before[1] = y[IV + 1]
    if rate_measured:
        for side in range(n_legs):
            d.grf_normal_before[side] = _foot_normal_force(W, side, n_sph) / m.body_weight


@njit(cache=True, nogil=True, _nrt=False)
def integrate(m, d):
    """Stage 7: ``m.n_substeps`` substeps with excitations and cable forces held."""
    P = m.phys
    W = d.work
    h = m.dt_control / m.n_substeps
    for sub in range(m.n_substeps):
        if m.integrator == Integrator.FAST:
            if sub > 0:
                forces(P, W, d.y, d.controls, m.slope)
                activation_rates(P, W, d.y, d.excitation)
            if not semi_implicit_step(P, W, d.y, h):
                return Status.SINGULAR
        else:
            if not rk4_step(P, W, d.y, d.excitation, d.controls, m.slope, h, d.ytmp, d.k1,
                            d.k2, d.k3, d.k4):
                return Status.SINGULAR
    return Status.RUNNING


@njit(cache=True, nogil=True, _nrt=False)
def step1(m, d):
    """Stages 1-3 of a control step; returns Status.NONFINITE on a bad state, else RUNNING."""
    y = d.y
    for i in range(y.shape[0]):
        if not np.isfinite(y[i]):
            d.counters[Counter.BAD_INDEX] = i
            d.counters[Counter.STATUS] = Status.NONFINITE
            return Status.NONFINITE
    sense(m, d)
    c = d.com
    if not (c[Com.HEIGHT] < MAX_COM_HEIGHT_M and abs(c[Com.VX]) < MAX_COM_SPEED_M_S
            and abs(c[Com.VY]) < MAX_COM_SPEED_M_S):
        d.counters[Counter.STATUS] = Status.OUT_OF_BOUNDS
        return Status.OUT_OF_BOUNDS
    gait_phase(m, d)
    muscle_controller(m, d)
    return Status.RUNNING


@njit(cache=True, nogil=True, _nrt=False)
def step2(m, d):
    """Stages 4-7 of a control step (after :func:`step1`); returns a :class:`Status`."""
    step = d.counters[Counter.STEP]
    t = step * m.dt_control
    stalled = False
    for side in range(d.last_strike.shape[0]):
        last = d.last_strike[side] if d.last_strike[side] >= 0.0 else 0.0
        if t - last > m.max_step_interval:
            stalled = True
    exo_controller(m, d)
    if m.rate_limited:
        device_limits(m, d)
    if m.perturbation_time.shape[0] > 0:
        perturbation(m, d)
    _apply_controls(m, d)
    measures(m, d)
    if m.range_quantity.shape[0] > 0:
        range_measures(m, d)
    row = d.counters[Counter.ROW]
    if row < d.rec.shape[0]:
        if record_row(m, d, t, d.rec[row]) != d.rec.shape[1]:
            raise ValueError("record_row: columns written differ from the buffer's width")
        d.counters[Counter.ROW] = row + 1
    status = Status.RUNNING
    if d.com[Com.HEIGHT] < m.fall_fraction * d.measures[Measure.COM_HEIGHT_START_M]:
        status = Status.FELL
    elif stalled:
        status = Status.STALLED
    else:
        status = integrate(m, d)
        if status == Status.RUNNING:
            d.counters[Counter.STEP] = step + 1
    d.counters[Counter.STATUS] = status
    return status


@njit(cache=True, nogil=True, _nrt=False)
def step(m, d, n):
    """Advance up to ``n`` control steps; returns Status.DONE or the status that stopped it."""
    for _ in range(n):
        status = step1(m, d)
        if status != Status.RUNNING:
            return status
        status = step2(m, d)
        if status != Status.RUNNING:
            return status
    d.counters[Counter.STATUS] = Status.DONE
    return Status.DONE


@njit(cache=True, nogil=True)
def step_population(m, datas, n, status):
    """:func:`step` for each of many data sharing one model, in one compiled call.

    ``datas`` is a ``numba.typed.List`` of :data:`SimData`; ``status[i]`` receives candidate
    i's result. Each candidate runs exactly the code of :func:`step`, so the results are
    bitwise those of one-at-a-time evaluation. The call releases the GIL: threads running it
    on disjoint chunks of a population run in parallel (``exogait.core.population``).
    """
    for i in range(len(datas)):
        status[i] = step(m, datas[i], n)
