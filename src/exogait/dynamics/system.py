"""The coupled system's right-hand side and its integrators (compiled kernels).

State vector ``y`` (float64[50]): q[0:11], q'[11:22], fibre lengths l_M[22:36], activations
a[36:50]; muscles in the order r_TA..r_ILI, l_TA..l_ILI.

:func:`forces` evaluates everything at a state except the interaction torque and the solve:
kinematics, D(q), h = C q' + G, muscle paths and forces (Q += F_T r), contact, knee limits and the
cable, leaving ``W.D`` and ``W.rhs = Q - h``. The steppers then:

* ``semi_implicit_step`` (default mode): symplectic Euler with the linear interaction implicit,
  (D + h (d_int + h k_int) B^T B) v+ = D v + h rhs - h B^T k_int B q,  q+ = q + h v+,
  l_M+ = l_M + h l_M', a+ = a + h a'; B^T B couples q_h and q_e of each side. One linear solve a
  step; stable for any k_int, d_int >= 0 (decisions.md D9). The contact forces are made linearly
  implicit the same way: per sphere in contact, with Jn, Jt the rows mapping q' to the contact
  point's normal and tangential velocity, A += h^2 k_n Jn^T Jn + h (c_n Jn^T Jn + c_t Jt^T Jt)
  and b += h (c_n Jn^T Jn + c_t Jt^T Jt) v, where k_n = dF_N/d(delta), c_n = dF_N/d(delta') and
  c_t = -dF_f/dv (>= 0). The forces themselves stay those at the current state, so the scheme is
  consistent for any such coefficients; the implicit part removes the step-size limit of stiff
  friction near zero slip (F_N (mu_d + 2 (mu_s - mu_d)) / v_t).
* ``rk4_step`` (paper mode, D22): classical RK4 on everything but the interaction, which is
  applied as an implicit-Euler half step before and after (a symmetric splitting, first order
  because the kicks are implicit Euler), since an explicit step of the stiff coupling is
  unstable at 0.5 ms (decisions.md D9).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from exogait.dynamics.contact import (
    friction_force,
    friction_slope,
    normal_force,
    sphere_ground,
)
from exogait.dynamics.interaction import cable_geometry, interaction_torque
from exogait.dynamics.skeleton import (
    add_point_force,
    add_point_gradient,
    body_point_velocity,
    cholesky_solve,
    kinematics,
    mass_matrix_bias,
    trig_point,
)
from exogait.model.loader import ANKLE, EXO, HIP, KNEE, N_DOF, N_MUS, Model
from exogait.muscle.activation import activation_rate
from exogait.muscle.curves import curve_value
from exogait.muscle.hill import N_MUSCLE_SCRATCH, min_fiber_length, muscle_states
from exogait.muscle.paths import path_lengths

NY = 2 * N_DOF + 2 * N_MUS
IQ, IV, ILM, IA = 0, N_DOF, 2 * N_DOF, 2 * N_DOF + N_MUS
N_MUS_OUT = 11

Params = namedtuple("Params", [
    "parent", "coord", "joint_offset", "com", "mass", "inertia", "gravity",
    "path_start", "path_seg", "path_xy", "path_z",
    "f_opt", "l_opt", "l_slack", "alpha_opt", "v_max", "l_min", "pen_height", "beta",
    "tau_act", "tau_deact", "a_min",
    "curve_afl", "curve_fv", "curve_pfl", "curve_tfl", "fv_max",
    "sphere_seg", "sphere_center", "sphere_radius", "contact",
    "knee_limit", "k_int", "d_int", "cable", "cable_max", "hip",
    "hip_idx", "knee_idx", "ankle_idx", "exo_idx", "muscle_mass", "slow_twitch",
    "act_coord", "act_max", "sphere_dofs",
])

Work = namedtuple("Work", [
    "theta", "omega", "origin", "origin_vel", "origin_acc_b", "D", "h", "Q", "rhs", "A", "L",
    "x", "cols", "lmt", "dlmt", "grad", "pts", "mus", "vguess", "grf", "tau_muscle",
    "tau_limit", "cable_len", "cable_arm", "tau_cable", "tau_int", "dy", "jc", "cc", "tau_act",
    "mus_scratch", "trig",
])


def chain_dofs(parent: np.ndarray, coord: np.ndarray, segment: int) -> list[int]:
    """Coordinates a point of ``segment`` moves with: x, y and the rotations root..segment.

    The columns of the point's Jacobian outside this list are zero (skeleton.py).
    """
    dofs = [0, 1]
    a = int(segment)
    while a >= 0:
        dofs.append(int(coord[a]))
        a = int(parent[a])
    return sorted(set(dofs))


def make_params(model: Model) -> Params:
    """Pack a :class:`Model` into the tuple of arrays the kernels take."""
    chains = [chain_dofs(model.parent, model.coord, s) for s in model.sphere_seg]
    sphere_dofs = np.full((len(chains), max(len(c) for c in chains)), -1, dtype=np.int64)
    for i, c in enumerate(chains):
        sphere_dofs[i, :len(c)] = c
    l_min = np.array([min_fiber_length(lo, ao) for lo, ao in zip(model.l_opt, model.alpha_opt,
                                                                  strict=True)])
    fv_max = float(curve_value(model.curve_fv, 50.0))
    # the step evaluates the tabulated curves (within 1e-13 of the Bezier curves)
    return Params(
        parent=model.parent, coord=model.coord, joint_offset=model.joint_offset,
        com=model.com, mass=model.mass, inertia=model.inertia, gravity=model.gravity,
        path_start=model.path_start, path_seg=model.path_seg, path_xy=model.path_xy,
        path_z=model.path_z, f_opt=model.f_opt, l_opt=model.l_opt, l_slack=model.l_slack,
        alpha_opt=model.alpha_opt, v_max=model.v_max, l_min=l_min,
        pen_height=model.l_opt * np.sin(model.alpha_opt), beta=model.fiber_damping,
        tau_act=model.tau_act, tau_deact=model.tau_deact, a_min=model.a_min,
        curve_afl=model.table_afl, curve_fv=model.table_fv, curve_pfl=model.table_pfl,
        curve_tfl=model.table_tfl, fv_max=fv_max,
        sphere_seg=model.sphere_seg, sphere_center=model.sphere_center,
        sphere_radius=model.sphere_radius, contact=model.contact,
        knee_limit=model.knee_limit, k_int=model.k_int, d_int=model.d_int,
        cable=model.cable, cable_max=model.cable_max_force,
        hip=np.array(model.joint_offset[1]),
        hip_idx=np.array(HIP, dtype=np.int64), knee_idx=np.array(KNEE, dtype=np.int64),
        ankle_idx=np.array(ANKLE, dtype=np.int64), exo_idx=np.array(EXO, dtype=np.int64),
        muscle_mass=model.muscle_mass, slow_twitch=model.slow_twitch,
        act_coord=model.actuator_coord, act_max=model.actuator_max,
        sphere_dofs=sphere_dofs,
    )


def make_work(model: Model) -> Work:
    """Allocate the kernels' scratch buffers (the mutable 'data' next to the model)."""
    n_pts = model.path_seg.shape[0]
    z = np.zeros
    return Work(
        theta=z(9), omega=z(9), origin=z((9, 2)), origin_vel=z((9, 2)), origin_acc_b=z((9, 2)),
        D=z((N_DOF, N_DOF)), h=z(N_DOF), Q=z(N_DOF), rhs=z(N_DOF), A=z((N_DOF, N_DOF)),
        L=z((N_DOF, N_DOF)), x=z(N_DOF), cols=z((5, 3)), lmt=z(N_MUS), dlmt=z(N_MUS),
        grad=z((N_MUS, N_DOF)), pts=z((n_pts, 2)), mus=z((N_MUS, N_MUS_OUT)), vguess=z(N_MUS),
        grf=z((4, 6)), tau_muscle=z(N_DOF), tau_limit=z(2), cable_len=z(2), cable_arm=z(2),
        tau_cable=z(2), tau_int=z(2), dy=z(NY), jc=z((4, 2, N_DOF)), cc=z((4, 3)),
        tau_act=z(model.actuator_coord.shape[0]),
        mus_scratch=z((N_MUS, N_MUSCLE_SCRATCH)), trig=z((model.parent.shape[0], 2)),
    )


@njit(cache=True, inline="always")
def _smooth_step(x):
    """0 for x <= 0, 1 for x >= 1, the quintic 10 x^3 - 15 x^4 + 6 x^5 between (C2)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    return x * x * x * (10.0 + x * (6.0 * x - 15.0))


@njit(cache=True, nogil=True, _nrt=False)
def _limit_torque(q, dq, lim):
    """Passive joint-limit torque (decisions.md D8), the reference model's CoordinateLimitForce.

    lim = [upper, lower, stiffness, damping, transition, enabled]. Beyond a limit a linear
    spring and a damper, both multiplied by a smooth step that rises from 0 at the limit to 1
    at ``transition`` past it: -(K (q - q_up) + c q') S((q - q_up) / transition) above the upper
    limit, (K (q_low - q) - c q') S((q_low - q) / transition) below the lower one.
    """
    if lim[5] == 0.0:
        return 0.0
    k = lim[2]
    c = lim[3]
    tr = lim[4]
    tau = 0.0
    e = q - lim[0]
    if e > 0.0:
        tau -= (k * e + c * dq) * _smooth_step(e / tr)
    e = lim[1] - q
    if e > 0.0:
        tau += (k * e - c * dq) * _smooth_step(e / tr)
    return tau


@njit(cache=True, nogil=True, _nrt=False)
def _skeleton(P, W, q, v):
    """Segment kinematics, D(q) and h = C q' + G into W."""
    kinematics(P.parent, P.coord, P.joint_offset, q, v, W.theta, W.omega, W.origin,
               W.origin_vel, W.origin_acc_b, W.trig)
    mass_matrix_bias(P.parent, P.coord, P.com, P.mass, P.inertia, P.gravity, W.trig, W.omega,
                     W.origin, W.origin_acc_b, W.D, W.h, W.cols)


@njit(cache=True, nogil=True, _nrt=False)
def forces(P, W, y, cable_force, slope):
    """Evaluate all forces at state ``y`` except the interaction; fills W (see module doc).

    ``cable_force``: the commanded cable forces (N, one per leg), then, where the model has
    torque actuators, their commanded torques (N m), then an external force on the pelvis
    (world x, y, N); missing entries count as 0.

    Also writes W.dy[ILM:IA] = l_M' (m/s). Activation rates need the excitation: see
    :func:`activation_rates`.
    """
    q = y[IQ:IV]
    v = y[IV:ILM]
    _skeleton(P, W, q, v)
    path_lengths(P.path_start, P.path_seg, P.path_xy, P.path_z, P.parent, P.coord, W.trig,
                 W.origin, v, W.lmt, W.dlmt, W.grad, W.pts)
    Q = W.Q
    Q[:] = 0.0
    muscle_states(y[IA:], y[ILM:IA], W.lmt, P.f_opt, P.l_opt, P.l_slack, P.pen_height, P.l_min,
                  P.beta, P.curve_afl, P.curve_fv, P.curve_pfl, P.curve_tfl, P.fv_max, W.vguess,
                  W.mus, W.mus_scratch)
    for m in range(N_MUS):
        lm = y[ILM + m]
        W.vguess[m] = W.mus[m, 1]
        ft = W.mus[m, 0]
        for j in range(N_DOF):
            Q[j] -= ft * W.grad[m, j]
        dl = W.mus[m, 1] * P.v_max[m]
        if lm <= P.l_min[m] and dl < 0.0:
            dl = 0.0
        W.dy[ILM + m] = dl
    for j in range(N_DOF):
        W.tau_muscle[j] = Q[j]
    # contact spheres
    k = P.contact[0]
    c = P.contact[1]
    nx = -np.sin(slope)
    ny = np.cos(slope)
    for i in range(4):
        s = P.sphere_seg[i]
        cx, cy = trig_point(s, P.sphere_center[i, 0], P.sphere_center[i, 1], W.trig, W.origin)
        depth, px, py = sphere_ground(cx, cy, P.sphere_radius[i], slope)
        fn = 0.0
        ff = 0.0
        W.cc[i, 0] = 0.0
        W.cc[i, 1] = 0.0
        W.cc[i, 2] = 0.0
        if depth > 0.0:
            vx, vy = body_point_velocity(s, px, py, W.omega, W.origin, W.origin_vel)
            rate = -(nx * vx + ny * vy)
            fn = normal_force(k, c, depth, rate)
            slip = ny * vx - nx * vy
            ff = friction_force(fn, slip, P.contact[2], P.contact[3], P.contact[4],
                                P.contact[5])
            fx = fn * nx + ff * ny
            fy = fn * ny - ff * nx
            add_point_force(s, px, py, fx, fy, P.parent, P.coord, W.origin, Q)
            if fn > 0.0:
                # local stiffness/damping for the linearly implicit step: normal stiffness
                # dF_N/d(delta), normal damping dF_N/d(delta'), friction damping -dF_f/dv
                sq = np.sqrt(depth)
                W.cc[i, 0] = 1.5 * k * sq * (1.0 + 1.5 * c * rate)
                W.cc[i, 1] = 1.5 * c * k * depth * sq
                W.cc[i, 2] = fn * friction_slope(slip, P.contact[2], P.contact[3],
                                                 P.contact[4], P.contact[5])
                for j in range(N_DOF):
                    W.jc[i, 0, j] = 0.0
                    W.jc[i, 1, j] = 0.0
                add_point_gradient(s, px, py, nx, ny, 1.0, P.parent, P.coord, W.origin,
                                   W.jc[i, 0])
                add_point_gradient(s, px, py, ny, -nx, 1.0, P.parent, P.coord, W.origin,
                                   W.jc[i, 1])
        else:
            fx = 0.0
            fy = 0.0
        W.grf[i, 0] = fn
        W.grf[i, 1] = ff
        W.grf[i, 2] = fx
        W.grf[i, 3] = fy
        W.grf[i, 4] = px
        W.grf[i, 5] = depth
    # knee limits and the exoskeleton cable
    for side in range(2):
        jk = P.knee_idx[side]
        t = _limit_torque(q[jk], v[jk], P.knee_limit)
        W.tau_limit[side] = t
        Q[jk] += t
        je = P.exo_idx[side]
        length, arm = cable_geometry(P.cable, P.hip[0], P.hip[1], q[je])
        f = cable_force[side]
        if f < 0.0:
            f = 0.0
        elif f > P.cable_max:
            f = P.cable_max
        W.cable_len[side] = length
        W.cable_arm[side] = arm
        W.tau_cable[side] = -f * arm
        Q[je] += -f * arm
        W.tau_int[side] = interaction_torque(P.k_int, P.d_int, q[P.hip_idx[side]], q[je],
                                             v[P.hip_idx[side]], v[je])
    # ideal torque actuators: their commands follow the cable forces in ``cable_force``
    n_cable = P.exo_idx.shape[0]
    n_act = P.act_coord.shape[0]
    for k in range(n_act):
        tau = 0.0
        if n_cable + k < cable_force.shape[0]:
            tau = min(max(cable_force[n_cable + k], -P.act_max[k]), P.act_max[k])
        W.tau_act[k] = tau
        Q[P.act_coord[k]] += tau
    # an external force at the pelvis (the upper body's origin), world x and y, N: on the root's
    # translations, so its generalised force is the force itself
    i_push = n_cable + n_act
    if i_push + 1 < cable_force.shape[0]:
        Q[IQ + 0] += cable_force[i_push]
        Q[IQ + 1] += cable_force[i_push + 1]
    for j in range(N_DOF):
        W.rhs[j] = Q[j] - W.h[j]


@njit(cache=True, nogil=True, _nrt=False)
def activation_rates(P, W, y, exc):
    """W.dy[IA:] = a' for excitations ``exc`` (eqs. 9-10)."""
    for m in range(N_MUS):
        W.dy[IA + m] = activation_rate(exc[m], y[IA + m], P.tau_act, P.tau_deact, P.a_min)


@njit(cache=True, nogil=True, _nrt=False)
def _add_interaction_matrix(P, A, coef):
    """A += coef * B^T B for both sides (B = e_exo - e_hip)."""
    for side in range(2):
        i = P.hip_idx[side]
        e = P.exo_idx[side]
        A[i, i] += coef
        A[e, e] += coef
        A[i, e] -= coef
        A[e, i] -= coef


@njit(cache=True, nogil=True, _nrt=False)
def semi_implicit_step(P, W, y, h):
    """Advance ``y`` by h in place, using W as left by :func:`forces` + :func:`activation_rates`.

    Returns False if the linear system is not positive definite.
    """
    A = W.A
    for i in range(N_DOF):
        s = 0.0
        for j in range(N_DOF):
            A[i, j] = W.D[i, j]
            s += W.D[i, j] * y[IV + j]
        W.Q[i] = s + h * W.rhs[i]  # reuse Q as the right-hand side buffer
    _add_interaction_matrix(P, A, h * (P.d_int + h * P.k_int))
    for side in range(2):
        i = P.hip_idx[side]
        e = P.exo_idx[side]
        f = h * P.k_int * (y[IQ + e] - y[IQ + i])
        W.Q[e] -= f
        W.Q[i] += f
    # contact, linearly implicit: A += h^2 k_n Jn^T Jn + h (c_n Jn^T Jn + c_t Jt^T Jt),
    # b += h (c_n Jn^T Jn + c_t Jt^T Jt) v (the forces at v themselves are in rhs)
    for sph in range(4):
        kn = W.cc[sph, 0]
        cn = W.cc[sph, 1]
        ct = W.cc[sph, 2]
        if kn == 0.0 and cn == 0.0 and ct == 0.0:
            continue
        an = h * h * kn + h * cn
        at = h * ct
        jn = W.jc[sph, 0]
        jt = W.jc[sph, 1]
        vn = 0.0
        vt = 0.0
        for j in range(N_DOF):
            vn += jn[j] * y[IV + j]
            vt += jt[j] * y[IV + j]
        # only the coordinates of the sphere's chain: the other columns of jn, jt are zero
        # (so skipping them leaves every sum bitwise as it was)
        dofs = P.sphere_dofs[sph]
        for ia in range(dofs.shape[0]):
            a = dofs[ia]
            if a < 0 or (jn[a] == 0.0 and jt[a] == 0.0):
                continue
            W.Q[a] += h * (cn * jn[a] * vn + ct * jt[a] * vt)
            for ib in range(dofs.shape[0]):
                b = dofs[ib]
                if b >= 0:
                    A[a, b] += an * jn[a] * jn[b] + at * jt[a] * jt[b]
    if not cholesky_solve(A, W.Q, W.x, W.L):
        return False
    for j in range(N_DOF):
        y[IV + j] = W.x[j]
        y[IQ + j] += h * W.x[j]
    for m in range(N_MUS):
        lm = y[ILM + m] + h * W.dy[ILM + m]
        y[ILM + m] = lm if lm > P.l_min[m] else P.l_min[m]
        a = y[IA + m] + h * W.dy[IA + m]
        if a < P.a_min:
            a = P.a_min
        elif a > 1.0:
            a = 1.0
        y[IA + m] = a
    return True


@njit(cache=True, nogil=True, _nrt=False)
def accelerations(P, W, with_interaction, y):
    """W.dy[IV:ILM] = q'' from D q'' = rhs (+ interaction), W.dy[IQ:IV] = q'."""
    for j in range(N_DOF):
        W.Q[j] = W.rhs[j]
        W.dy[IQ + j] = y[IV + j]
    if with_interaction:
        for side in range(2):
            t = W.tau_int[side]
            W.Q[P.hip_idx[side]] += t
            W.Q[P.exo_idx[side]] -= t
    ok = cholesky_solve(W.D, W.Q, W.x, W.L)
    for j in range(N_DOF):
        W.dy[IV + j] = W.x[j]
    return ok


@njit(cache=True, nogil=True, _nrt=False)
def derivative(P, W, y, exc, cable_force, slope, with_interaction, dy):
    """Full right-hand side dy/dt (for reference integrators and tests)."""
    forces(P, W, y, cable_force, slope)
    activation_rates(P, W, y, exc)
    ok = accelerations(P, W, with_interaction, y)
    for i in range(NY):
        dy[i] = W.dy[i]
    return ok


@njit(cache=True, nogil=True, _nrt=False)
def interaction_half_step(P, W, y, tau):
    """Velocity kick of the interaction over tau: damping implicit, spring at the current q.

    (D + tau d_int B^T B) v+ = D v - tau B^T k_int B q; positions are left to the RK4 drift.
    """
    q = y[IQ:IV]
    v = y[IV:ILM]
    _skeleton(P, W, q, v)
    A = W.A
    for i in range(N_DOF):
        s = 0.0
        for j in range(N_DOF):
            A[i, j] = W.D[i, j]
            s += W.D[i, j] * v[j]
        W.Q[i] = s
    _add_interaction_matrix(P, A, tau * P.d_int)
    for side in range(2):
        i = P.hip_idx[side]
        e = P.exo_idx[side]
        f = tau * P.k_int * (q[e] - q[i])
        W.Q[e] -= f
        W.Q[i] += f
    ok = cholesky_solve(A, W.Q, W.x, W.L)
    for j in range(N_DOF):
        y[IV + j] = W.x[j]
    return ok


@njit(cache=True, nogil=True, _nrt=False)
def rk4_step(P, W, y, exc, cable_force, slope, h, ytmp, k1, k2, k3, k4):
    """Paper mode: interaction half step, RK4 on the rest, interaction half step.

    The half steps are implicit-Euler velocity kicks (:func:`interaction_half_step`), so the
    splitting is first order in h; the state after the first kick differs from the one the
    control step evaluated, so k1 is evaluated anew.
    """
    ok = interaction_half_step(P, W, y, 0.5 * h)
    derivative(P, W, y, exc, cable_force, slope, False, k1)
    for i in range(NY):
        ytmp[i] = y[i] + 0.5 * h * k1[i]
    derivative(P, W, ytmp, exc, cable_force, slope, False, k2)
    for i in range(NY):
        ytmp[i] = y[i] + 0.5 * h * k2[i]
    derivative(P, W, ytmp, exc, cable_force, slope, False, k3)
    for i in range(NY):
        ytmp[i] = y[i] + h * k3[i]
    ok = derivative(P, W, ytmp, exc, cable_force, slope, False, k4) and ok
    for i in range(NY):
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    for m in range(N_MUS):
        if y[ILM + m] < P.l_min[m]:
            y[ILM + m] = P.l_min[m]
        a = y[IA + m]
        if a < P.a_min:
            y[IA + m] = P.a_min
        elif a > 1.0:
            y[IA + m] = 1.0
    ok = interaction_half_step(P, W, y, 0.5 * h) and ok
    return ok


@njit(cache=True, nogil=True, _nrt=False)
def initial_load_offset(P, W, y, slope, load, k, yy, cable):
    """Height offset (m) at which the spheres' elastic forces k delta^1.5 sum to ``load`` N.

    Bisection on [-0.5, 0.5] m, 45 halvings (below 1e-13 m): the elastic force sum is monotone
    in the offset. ``yy`` (float64[NY]) and ``cable`` (zeros, float64[n_legs]) are scratch.
    """
    lo = -0.5
    hi = 0.5
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        for i in range(y.shape[0]):
            yy[i] = y[i]
        yy[IQ + 1] += mid
        forces(P, W, yy, cable, slope)
        f = 0.0
        for i in range(W.grf.shape[0]):
            depth = W.grf[i, 5]
            if depth < 0.0:
                depth = 0.0
            f += k * depth ** 1.5
        if f - load > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
