"""Multibody kernels of exogait.dynamics.skeleton: mass matrix, bias forces, point forces, energy.

The passive, undamped, contact-free skeleton (D q'' = -h, plus an optional conservative
interaction spring) must conserve T + V (D14). Its right-hand side is built here directly
from the kernels ``kinematics`` + ``mass_matrix_bias`` + ``cholesky_solve``: no muscles, no
contact (the model starts high above the ground and is never checked against it), Q = 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from exogait.dynamics.interaction import interaction_torque
from exogait.dynamics.skeleton import (
    N_DOF,
    add_point_force,
    body_point,
    cholesky_solve,
    energy,
    kinematics,
    mass_matrix_bias,
)
from exogait.model.loader import EXO, HIP, SEG_EXO, load_model


class Skeleton:
    """Pure rigid-body model: D, h, energy and q'' from the compiled kernels."""

    def __init__(self, model, k_spring=0.0):
        self.m = model
        self.k_spring = k_spring  # conservative hip-exo spring, N m/rad (0: free exo pendula)
        self.theta = np.zeros(9)
        self.omega = np.zeros(9)
        self.origin = np.zeros((9, 2))
        self.origin_vel = np.zeros((9, 2))
        self.origin_acc_b = np.zeros((9, 2))
        self.D = np.zeros((N_DOF, N_DOF))
        self.h = np.zeros(N_DOF)
        self.cols = np.zeros((5, 3))
        self.trig = np.zeros((model.parent.shape[0], 2))
        self.L = np.zeros((N_DOF, N_DOF))
        self.x = np.zeros(N_DOF)

    def kin(self, q, qd):
        m = self.m
        kinematics(m.parent, m.coord, m.joint_offset, q, qd, self.theta, self.omega, self.origin,
                   self.origin_vel, self.origin_acc_b, self.trig)

    def dyn(self, q, qd):
        """D(q) and h(q, qd) (copies)."""
        m = self.m
        self.kin(q, qd)
        mass_matrix_bias(m.parent, m.coord, m.com, m.mass, m.inertia, m.gravity, self.trig,
                         self.omega, self.origin, self.origin_acc_b, self.D, self.h, self.cols)
        return self.D.copy(), self.h.copy()

    def rhs(self, y):
        q = y[:N_DOF]
        qd = y[N_DOF:]
        D, h = self.dyn(q, qd)
        b = -h
        for hip, exo in zip(HIP, EXO, strict=True):
            if self.k_spring != 0.0:
                tau = interaction_torque(self.k_spring, 0.0, q[hip], q[exo], qd[hip], qd[exo])
                b[hip] += tau
                b[exo] -= tau
        assert cholesky_solve(D, b, self.x, self.L)
        return np.concatenate([qd, self.x])

    def energy(self, y):
        """(T, V) of the segments plus the spring energy (added to V)."""
        m = self.m
        q = y[:N_DOF]
        self.kin(q, y[N_DOF:])
        T, V = energy(m.com, m.mass, m.inertia, m.gravity, self.theta, self.omega, self.origin,
                      self.origin_vel)
        for hip, exo in zip(HIP, EXO, strict=True):
            V += 0.5 * self.k_spring * (q[exo] - q[hip]) ** 2
        return T, V

    def exo_energy(self, y):
        """Kinetic + potential energy of the two exoskeleton segments alone."""
        m = self.m
        self.kin(y[:N_DOF], y[N_DOF:])
        e = 0.0
        for s in SEG_EXO:
            mass = np.zeros(9)
            inertia = np.zeros(9)
            mass[s] = m.mass[s]
            inertia[s] = m.inertia[s]
            T, V = energy(m.com, mass, inertia, m.gravity, self.theta, self.omega, self.origin,
                          self.origin_vel)
            e += T + V
        return e


def random_q(rng):
    q = np.empty(N_DOF)
    q[0] = rng.uniform(-1.0, 1.0)
    q[1] = rng.uniform(5.0, 10.0)  # high above the ground
    q[2:] = rng.uniform(-np.pi, np.pi, N_DOF - 2)
    return q


@pytest.fixture(scope="module")
def model():
    return load_model()


def test_mass_matrix_symmetric_positive_definite(model):
    sk = Skeleton(model)
    rng = np.random.default_rng(1)
    for _ in range(250):
        q = random_q(rng)
        D, _ = sk.dyn(q, rng.normal(size=N_DOF))
        assert np.all(np.isfinite(D))
        assert np.max(np.abs(D - D.T)) <= 1e-14 * np.max(np.abs(D))
        ev = np.linalg.eigvalsh(D)
        assert ev[0] > 0.0
        # the smallest eigenvalue is the lightest segment's rotational inertia scale
        assert ev[0] > 1e-4
        assert np.isclose(D[0, 0], model.total_mass) and np.isclose(D[1, 1], model.total_mass)


def test_mass_matrix_matches_kinetic_energy(model):
    """qd^T D qd / 2 equals the segments' kinetic energy (S10), for any q, qd."""
    sk = Skeleton(model)
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = random_q(rng)
        qd = rng.normal(size=N_DOF)
        D, _ = sk.dyn(q, qd)
        T, _ = sk.energy(np.concatenate([q, qd]))
        assert abs(0.5 * qd @ D @ qd - T) <= 1e-12 * T


def test_gravity_term_is_gradient_of_potential(model):
    sk = Skeleton(model)
    rng = np.random.default_rng(3)
    eps = 1e-6
    for _ in range(20):
        q = random_q(rng)
        _, G = sk.dyn(q, np.zeros(N_DOF))
        grad = np.zeros(N_DOF)
        for i in range(N_DOF):
            e = np.zeros(N_DOF)
            e[i] = eps
            vp = sk.energy(np.concatenate([q + e, np.zeros(N_DOF)]))[1]
            vm = sk.energy(np.concatenate([q - e, np.zeros(N_DOF)]))[1]
            grad[i] = (vp - vm) / (2 * eps)
        assert np.allclose(G, grad, rtol=0, atol=1e-6 * np.max(np.abs(G)))


def test_coriolis_term_matches_finite_difference_definition(model):
    """C(q, qd) qd = h(q, qd) - G(q) = dD/dt qd - 1/2 d(qd^T D qd)/dq."""
    sk = Skeleton(model)
    rng = np.random.default_rng(4)
    eps = 1e-6
    for _ in range(20):
        q = random_q(rng)
        qd = rng.normal(scale=2.0, size=N_DOF)
        _, h = sk.dyn(q, qd)
        _, G = sk.dyn(q, np.zeros(N_DOF))
        c_kernel = h - G
        dp, _ = sk.dyn(q + eps * qd, qd)
        dm, _ = sk.dyn(q - eps * qd, qd)
        ddot_qd = (dp - dm) / (2 * eps) @ qd
        grad = np.zeros(N_DOF)
        for i in range(N_DOF):
            e = np.zeros(N_DOF)
            e[i] = eps
            dp, _ = sk.dyn(q + e, qd)
            dm, _ = sk.dyn(q - e, qd)
            grad[i] = 0.5 * (qd @ dp @ qd - qd @ dm @ qd) / (2 * eps)
        c_fd = ddot_qd - grad
        scale = np.max(np.abs(c_fd))
        assert scale > 1.0
        assert np.max(np.abs(c_kernel - c_fd)) <= 1e-6 * scale


def test_point_force_is_jacobian_transpose(model):
    """add_point_force gives J^T F with J = dp/dq of the body-fixed point (finite differences)."""
    sk = Skeleton(model)
    rng = np.random.default_rng(5)
    eps = 1e-6
    for _ in range(30):
        q = random_q(rng)
        s = int(rng.integers(0, 9))
        local = rng.uniform(-0.3, 0.3, 2)
        f = rng.uniform(-1.0, 1.0, 2)
        sk.kin(q, np.zeros(N_DOF))
        px, py = body_point(s, local[0], local[1], sk.theta, sk.origin)
        Q = np.zeros(N_DOF)
        add_point_force(s, px, py, f[0], f[1], model.parent, model.coord, sk.origin, Q)
        J = np.zeros((2, N_DOF))
        for i in range(N_DOF):
            e = np.zeros(N_DOF)
            e[i] = eps
            sk.kin(q + e, np.zeros(N_DOF))
            p_plus = np.array(body_point(s, local[0], local[1], sk.theta, sk.origin))
            sk.kin(q - e, np.zeros(N_DOF))
            p_minus = np.array(body_point(s, local[0], local[1], sk.theta, sk.origin))
            J[:, i] = (p_plus - p_minus) / (2 * eps)
        assert np.max(np.abs(Q - J.T @ f)) < 1e-7


def rk4(f, y, h, n, callback):
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        callback(y)
    return y


def _random_walking_like_state(rng):
    q = np.zeros(N_DOF)
    q[1] = 10.0
    q[2] = rng.uniform(-0.3, 0.3)
    for hip, exo in zip(HIP, EXO, strict=True):
        q[hip] = rng.uniform(-0.5, 0.5)
        q[hip + 1] = rng.uniform(-1.2, -0.1)  # knee
        q[hip + 2] = rng.uniform(-0.4, 0.4)  # ankle
        q[exo] = q[hip] + rng.uniform(-0.3, 0.3)
    qd = rng.uniform(-2.0, 2.0, N_DOF)
    qd[:2] = rng.uniform(-0.5, 0.5, 2)
    return np.concatenate([q, qd])


@pytest.mark.parametrize("k_spring", [0.0, 20.0])
def test_energy_conservation_passive_undamped(model, k_spring):
    """RK4 at 0.2 ms over 2 s of the free, contact-free skeleton conserves T + V.

    k_spring = 0: k_int = d_int = 0, the exoskeleton segments are free pendula about the hips
    (their energy changes, the total does not). k_spring > 0: a conservative interaction spring
    placed as in eq. (30) (+tau on the hip, -tau on the exo coordinate), with its energy
    k phi^2 / 2 in V: checks the virtual-work placement of the interaction torque (D14).
    """
    sk = Skeleton(model, k_spring)
    y0 = _random_walking_like_state(np.random.default_rng(6))
    T0, V0 = sk.energy(y0)
    E0 = T0 + V0
    drift = [0.0]
    exo_e = [sk.exo_energy(y0)]

    def cb(y):
        T, V = sk.energy(y)
        drift[0] = max(drift[0], abs(T + V - E0))
        exo_e.append(sk.exo_energy(y))

    y = rk4(sk.rhs, y0, 2e-4, 10000, cb)
    T1, _ = sk.energy(y)
    rel = drift[0] / T0
    print(f"k_spring={k_spring}: T0={T0:.3f} J, T(2 s)={T1:.1f} J, "
          f"max |E-E0|/T0 = {rel:.2e}")
    assert y[1] < y0[1] - 10.0  # it fell freely (no contact)
    assert rel < 1e-6
    # the exo segments take part: their own energy changes by far more than the drift (the
    # joint reactions work on them), so the conservation above includes them
    exo_e = np.array(exo_e)
    print(f"exo segments' own energy range: {np.ptp(exo_e):.3f} J")
    assert np.ptp(exo_e) > 1e-3 * T0


def test_exo_segment_is_free_pendulum(model):
    """With k_int = d_int = 0 the exo thigh is a pendulum hanging from the hip of the upper body:
    its row of D couples it only to the upper-body coordinates, D[e, e] is its inertia about the
    hip axis, and with the upper body at rest h[e] is its gravity torque m g (x_com - x_hip)
    whatever the human legs do."""
    sk = Skeleton(model)
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = random_q(rng)
        qd = rng.normal(size=N_DOF)
        qd[:3] = 0.0
        D, h = sk.dyn(q, qd)
        for side, exo in enumerate(EXO):
            s = SEG_EXO[side]
            m = model.mass[s]
            c = model.com[s]
            assert np.isclose(D[exo, exo], model.inertia[s] + m * (c @ c), rtol=1e-13)
            others = [j for j in range(N_DOF) if j not in (0, 1, 2, exo)]
            assert np.all(D[exo, others] == 0.0)
            px, _ = body_point(s, c[0], c[1], sk.theta, sk.origin)
            assert np.isclose(h[exo], m * model.gravity * (px - sk.origin[s, 0]), rtol=1e-12,
                              atol=1e-12)


# OpenSim 4.6 CoordinateLimitForce of the reference model (2 N m/deg, 0.2 N m s/deg, limits
# -5 and -120 deg, transition 0.01 deg), probed with calcLimitForce: (angle deg, spring N m at
# rest, damping torque per rad/s). Without opensim installed these pin exogait's knee limit
# (D8); tests/test_opensim_oracle.py compares with OpenSim itself where it is installed.
OPENSIM_KNEE_LIMIT = (
    (-5.02, 0.0, 0.0),
    (-4.999, -1.712e-05, -0.09809037452633051),
    (-4.998, -0.00023168, -0.6637143098791257),
    (-4.995, -0.005, -5.729577951307379),
    (-4.992, -0.01507328, -10.795441592736639),
    (-4.98, -0.04, -11.459155902616464),
    (-4.0, -2.0, -11.459155902616464),
    (-119.99, 0.0, 0.0),
    (-120.001, 1.712e-05, -0.09809037452923945),
    (-120.005, 0.005, -5.729577951308232),
    (-120.009, 0.01784592, -11.361065528094318),
    (-121.0, 2.0, -11.459155902616464),
)


@pytest.mark.parametrize(("angle_deg", "spring", "damping"), OPENSIM_KNEE_LIMIT)
def test_knee_limit_is_opensims_coordinate_limit_force(angle_deg, spring, damping):
    from exogait.dynamics.system import _limit_torque

    lim = load_model().knee_limit
    q = np.radians(angle_deg)
    at_rest = _limit_torque(q, 0.0, lim)
    assert at_rest == pytest.approx(spring, rel=1e-9, abs=1e-12)
    assert _limit_torque(q, 1.0, lim) - at_rest == pytest.approx(damping, rel=1e-9, abs=1e-12)
    off = lim.copy()
    off[5] = 0.0  # [joint_limits] enabled = false
    assert _limit_torque(q, 1.0, off) == 0.0
