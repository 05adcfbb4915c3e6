"""exogait's model against OpenSim 4.6 on the model exported from the model TOML.

The OpenSim model is ``exogait export-model`` of the shipped ``h0914_exo.toml`` (the coupled
human + exoskeleton model, :mod:`exogait.interop.opensim_model`), written to a temporary directory
once per session, so these tests need only the ``opensim`` package, not the reference file.
OpenSim (Simbody) is an independent implementation of the same skeleton, muscle paths, contact and
Millard2012EquilibriumMuscle; these tests compare, at many seeded random states:

* the coordinate mapping and the joint positions / segment angles (kinematics);
* the mass matrix D(q) with ``SimbodyMatterSubsystem.calcM`` (all 11 coordinates, exoskeleton
  thighs included);
* the gravity vector G(q) and the velocity-product term C(q, q') q' (from -M u' with all forces
  but gravity switched off);
* the musculotendon lengths, lengthening speeds and moment arms of all 14 muscles, and the cable;
* the interaction torque (OpenSim BushingForce), the foot-ground contact (HuntCrossleyForce) and
  the knee limits (CoordinateLimitForce) as generalised forces;
* the Millard muscle: curve values and tendon force at a given fibre length, exogait's static
  equilibrium checked in OpenSim's own equations, and OpenSim's ``equilibrateMuscles``.

The comparison of the TOML and the export with the reference model ``H0914M_osim4.osim`` itself
(where that file is at hand, see ``conftest.REFERENCE_OSIM``) is in
``test_opensim_reference.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

osim = pytest.importorskip("opensim")

from exogait.dynamics.skeleton import add_point_force  # noqa: E402
from exogait.dynamics.system import IA, ILM, IV, forces, make_params, make_work  # noqa: E402
from exogait.interop.opensim_model import COORDINATE_NAMES, SEGMENT_NAMES  # noqa: E402
from exogait.model.loader import N_DOF, load_model  # noqa: E402
from exogait.muscle.hill import muscle_state, static_equilibrium_fiber_length  # noqa: E402

#: exogait coordinate index -> OpenSim coordinate name (all 11, exoskeleton thighs 6 and 10)
EXO_TO_OSIM = dict(sorted(COORDINATE_NAMES.items()))
HUMAN = tuple(EXO_TO_OSIM)  # all coordinates, exogait order (the name is historical)
EXO_COORDS = (6, 10)
HIPS = (3, 7)
#: per side: exogait indices of hip, knee, ankle
LEG = ((3, 4, 5), (7, 8, 9))
#: OpenSim muscle names in exogait's order, from the model file (the export's single source)
OSIM_MUSCLES = [f"{n}_{side}" for side in "rl" for n in load_model().reference_names]
#: exogait segment -> OpenSim joint whose child frame is the segment's origin, and its body
SEGMENT_JOINT = SEGMENT_NAMES
INTERACTION = ("interaction_r", "interaction_l")
CONTACT = ("contact_r_heel", "contact_r_toe", "contact_l_heel", "contact_l_toe")
KNEE_LIMITS = ("KneeLimit_r", "KneeLimit_l")

# ------------------------------------------------------------------------------------------------
# fixtures and helpers
# ------------------------------------------------------------------------------------------------


class _OsimModel:
    """One OpenSim model, its working state and exogait's coordinate map into its Q/U vectors."""

    def __init__(self, path, applies_force: bool, only: tuple[str, ...] = ()):
        """Load ``path``; with ``applies_force`` False every force but those named in ``only``
        is switched off."""
        self.model = osim.Model(str(path))
        if not applies_force:
            fs = self.model.updForceSet()
            for i in range(fs.getSize()):
                fs.get(i).set_appliesForce(fs.get(i).getName() in only)
        self.state = self.model.initSystem()
        cs = self.model.getCoordinateSet()
        self.coords = {j: cs.get(name) for j, name in EXO_TO_OSIM.items()}
        self.nq = self.state.getNQ()
        self.nu = self.state.getNU()
        self.qidx = np.array([self._index(j, "q") for j in HUMAN])
        self.uidx = np.array([self._index(j, "u") for j in HUMAN])
        mus = self.model.getMuscles()
        self.muscles = [
            osim.Millard2012EquilibriumMuscle.safeDownCast(mus.get(n)) for n in OSIM_MUSCLES
        ]
        self.matter = self.model.getMatterSubsystem()

    def _index(self, j, kind):
        """Index of exogait coordinate j in OpenSim's Q (kind 'q') or U ('u'), found by probing."""
        s = self.state
        s.setQ(osim.Vector(self.nq, 0.0))
        s.setU(osim.Vector(self.nu, 0.0))
        if kind == "q":
            self.coords[j].setValue(s, 0.5, False)
            v = s.getQ().to_numpy()
        else:
            self.coords[j].setSpeedValue(s, 0.5)
            v = s.getU().to_numpy()
        (nz,) = np.nonzero(v)
        assert len(nz) == 1 and v[nz[0]] == 0.5, (j, kind, v)
        return int(nz[0])

    def set(self, q, qd=None, stage="position"):
        """Set OpenSim's Q (and U) from exogait's q, q' (float64[11]) and realize ``stage``."""
        qv = np.zeros(self.nq)
        qv[self.qidx] = np.asarray(q)[list(HUMAN)]
        uv = np.zeros(self.nu)
        if qd is not None:
            uv[self.uidx] = np.asarray(qd)[list(HUMAN)]
        self.state.setQ(osim.Vector(qv.tolist()))
        self.state.setU(osim.Vector(uv.tolist()))
        getattr(self.model, "realize" + stage.capitalize())(self.state)

    def mass_matrix(self):
        """OpenSim's M, rows/columns in exogait's HUMAN order (9 x 9)."""
        m = osim.Matrix()
        self.matter.calcM(self.state, m)
        full = m.to_numpy()
        return full[np.ix_(self.uidx, self.uidx)]

    def udot(self):
        """OpenSim's u' (after realizeAcceleration), in exogait's HUMAN order."""
        return self.state.getUDot().to_numpy()[self.uidx]

    def coord_range(self, j):
        c = self.coords[j]
        return c.getRangeMin(), c.getRangeMax()


class _Exo:
    """exogait's model (the shipped TOML, the one exported) and kernels."""

    def __init__(self):
        self.model = load_model()
        self.P = make_params(self.model)
        self.W = make_work(self.model)

    def eval(self, q, qd=None):
        """Run ``forces`` at (q, q') with fibres at l_opt and a = 0.05; W holds the results."""
        y = np.zeros(ILM + 2 * len(self.model.f_opt))
        y[:N_DOF] = q
        if qd is not None:
            y[IV : IV + N_DOF] = qd
        y[ILM:IA] = self.model.l_opt
        y[IA:] = 0.05
        forces(self.P, self.W, y, np.zeros(2), 0.0)
        return self.W


@pytest.fixture(scope="module")
def osim_free(exported_osim):
    """OpenSim model with every force (muscles, contact, knee limits, interaction) switched
    off."""
    return _OsimModel(exported_osim, applies_force=False)


@pytest.fixture(scope="module")
def osim_full(exported_osim):
    """OpenSim model as in the file (muscles active)."""
    return _OsimModel(exported_osim, applies_force=True)


@pytest.fixture(scope="module")
def exo():
    return _Exo()


def osim_random_q(osm, rng, n, tilt=0.5, knee=None):
    """n random exogait q (n x 11): joint angles uniform in the .osim coordinate ranges,
    pelvis_tilt in [-tilt, tilt], pelvis tx in [-3, 3] m, ty in [-1, 2] m, exo = hip + a
    deflection N(0, 0.1 rad)."""
    q = np.zeros((n, N_DOF))
    for j in HUMAN:
        lo, hi = osm.coord_range(j)
        if j == 2:
            lo, hi = -tilt, tilt
        elif j == 0:
            lo, hi = -3.0, 3.0
        elif j in (4, 8) and knee is not None:
            lo, hi = knee
        q[:, j] = rng.uniform(lo, hi, n)
    for e, h in zip(EXO_COORDS, HIPS, strict=True):
        q[:, e] = q[:, h] + rng.normal(0.0, 0.1, n)
    return q


def osim_random_qd(rng, n):
    """n random exogait q' (n x 11): 1 m/s (pelvis), 3 rad/s (angles) standard deviations; the
    exoskeleton thighs at the hip's speed plus N(0, 0.3 rad/s)."""
    qd = rng.normal(0.0, 3.0, (n, N_DOF))
    qd[:, :2] = rng.normal(0.0, 1.0, (n, 2))
    for e, h in zip(EXO_COORDS, HIPS, strict=True):
        qd[:, e] = qd[:, h] + rng.normal(0.0, 0.3, n)
    return qd


def _rel(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


N_STATES = 120

# ------------------------------------------------------------------------------------------------
# 0. coordinate mapping and kinematics
# ------------------------------------------------------------------------------------------------


def test_osim_coordinate_order_and_kinematics(osim_free, exo):
    """The probe of OpenSim's Q/U (each coordinate moves exactly one entry) gives the mobility
    order; for the CustomJoint ground_pelvis u must equal q' (checked via getQDot), and every joint
    centre and body angle must equal exogait's segment origin and absolute angle (|err| < 1e-12)."""
    osm = osim_free
    # tilt, tx, ty (ground_pelvis), then the tree's mobilized-body order: femurs and exoskeleton
    # thighs, tibiae, calcanei
    names_in_u = [EXO_TO_OSIM[HUMAN[k]] for k in np.argsort(osm.uidx)]
    assert names_in_u == [
        "pelvis_tilt",
        "pelvis_tx",
        "pelvis_ty",
        "hip_flexion_r",
        "exo_flexion_r",
        "hip_flexion_l",
        "exo_flexion_l",
        "knee_angle_r",
        "knee_angle_l",
        "ankle_angle_r",
        "ankle_angle_l",
    ]
    np.testing.assert_array_equal(osm.qidx, osm.uidx)
    rng = np.random.default_rng(20240901)
    qs = osim_random_q(osm, rng, 30)
    qds = osim_random_qd(rng, 30)
    joints = osm.model.getJointSet()
    bodies = osm.model.getBodySet()
    max_pos = max_ang = max_qdot = 0.0
    for q, qd in zip(qs, qds, strict=True):
        osm.set(q, qd, stage="velocity")
        s = osm.state
        # u == q' for every mobilizer (pelvis rotation, translations and the pins)
        qdot = s.getQDot().to_numpy()[osm.qidx]
        max_qdot = max(max_qdot, np.abs(qdot - qd[list(HUMAN)]).max())
        pelvis = bodies.get("pelvis").getPositionInGround(s).to_numpy()
        np.testing.assert_allclose(pelvis, [q[0], q[1], 0.0], atol=1e-14)
        W = exo.eval(q, qd)
        for seg, (jname, bname) in SEGMENT_JOINT.items():
            p = joints.get(jname).getChildFrame().getPositionInGround(s).to_numpy()
            max_pos = max(max_pos, np.abs(p[:2] - W.origin[seg]).max())
            xyz = bodies.get(bname).getTransformInGround(s).R().convertRotationToBodyFixedXYZ()
            assert abs(xyz[0]) < 1e-14 and abs(xyz[1]) < 1e-14  # planar: rotation about z only
            d = (xyz[2] - W.theta[seg] + np.pi) % (2 * np.pi) - np.pi
            max_ang = max(max_ang, abs(d))
    assert max_qdot < 1e-14
    assert max_pos < 1e-12, max_pos
    assert max_ang < 1e-12, max_ang


# ------------------------------------------------------------------------------------------------
# 1. mass matrix
# ------------------------------------------------------------------------------------------------


def test_osim_mass_matrix(osim_free, exo):
    """D(q) (all 11 coordinates, the exoskeleton thighs included) equals OpenSim's calcM at 120
    random states: ||D - M||_F / ||M||_F < 1e-9 (both are exact rigid-body formulas in double
    precision); the exoskeleton's own rows are checked to the same relative accuracy."""
    osm = osim_free
    rng = np.random.default_rng(1)
    h = list(HUMAN)
    worst = worst_exo = 0.0
    for q in osim_random_q(osm, rng, N_STATES):
        osm.set(q)
        m_os = osm.mass_matrix()
        assert np.abs(m_os - m_os.T).max() < 1e-12 * np.abs(m_os).max()
        D = exo.eval(q).D
        worst = max(worst, _rel(D[np.ix_(h, h)], m_os))
        e = list(EXO_COORDS)
        worst_exo = max(worst_exo, _rel(D[e, :], m_os[[h.index(j) for j in e], :]))
    assert worst < 1e-9, worst
    assert worst_exo < 1e-9, worst_exo


# ------------------------------------------------------------------------------------------------
# 2. gravity and velocity-product forces
# ------------------------------------------------------------------------------------------------


def _osim_bias(osm, q, qd):
    """C(q, u) u + G(q) from OpenSim: with no applied force but gravity, M u' = -(C u + G)."""
    osm.set(q, qd, stage="acceleration")
    return -osm.mass_matrix() @ osm.udot()


def test_osim_gravity(osim_free, exo):
    """G(q) = W.h at q' = 0 equals OpenSim's -M u' (all forces off, u = 0) at 120 random states:
    ||G - G_os|| / ||G_os|| < 1e-9 (gravity as in the model file, the exoskeleton's mass
    included).

    (The tree floats freely, so in OpenSim u' = (0, -g, 0, ...) and G_os = g M[:, ty]: the check
    ties exogait's separately coded gravity vector to OpenSim's inertia.)"""
    osm = osim_free
    rng = np.random.default_rng(2)
    h = list(HUMAN)
    worst = 0.0
    for q in osim_random_q(osm, rng, N_STATES):
        g_os = _osim_bias(osm, q, None)
        g = exo.eval(q).h
        worst = max(worst, _rel(g[h], g_os))
    assert worst < 1e-9, worst


def test_osim_coriolis_centrifugal(osim_free, exo):
    """C(q, q') q' + G(q) = W.h equals OpenSim's -M u' at 120 random (q, q') (q' ~ 1 m/s and
    3 rad/s rms): ||h - h_os|| / ||h_os|| < 1e-9; and the velocity-product part alone
    (h - G, compared with h_os - G_os) agrees to 1e-9 of its own norm."""
    osm = osim_free
    rng = np.random.default_rng(3)
    h = list(HUMAN)
    worst = worst_c = 0.0
    qs = osim_random_q(osm, rng, N_STATES)
    qds = osim_random_qd(rng, N_STATES)
    for q, qd in zip(qs, qds, strict=True):
        b_os = _osim_bias(osm, q, qd)
        g_os = _osim_bias(osm, q, None)
        b = exo.eval(q, qd).h.copy()
        g = exo.eval(q).h.copy()
        worst = max(worst, _rel(b[h], b_os))
        worst_c = max(worst_c, _rel(b[h] - g[h], b_os - g_os))
    assert worst < 1e-9, worst
    assert worst_c < 1e-9, worst_c


# ------------------------------------------------------------------------------------------------
# 3. musculotendon lengths, speeds and moment arms
# ------------------------------------------------------------------------------------------------


def _path_states(osm, rng):
    """Sweeps of each leg joint over its .osim range (41 points, other joints random), plus 80
    random combined postures."""
    qs = []
    for side in range(2):
        for j in LEG[side]:
            lo, hi = osm.coord_range(j)
            base = osim_random_q(osm, rng, 1)[0]
            for v in np.linspace(lo, hi, 41):
                q = base.copy()
                q[j] = v
                q[EXO_COORDS[side]] = q[HIPS[side]]
                qs.append(q)
    qs.extend(osim_random_q(osm, rng, 80))
    return np.array(qs)


def test_osim_muscle_lengths_and_moment_arms(osim_full, exo):
    """For all 14 muscles over joint sweeps and random postures: l_MT equals muscle.getLength
    (|err| < 1e-6 m), the moment arm -dl_MT/dq equals muscle.computeMomentArm for the muscle's
    hip, knee and ankle (|err| < 1e-6 m), and dl_MT/dt = W.dlmt equals getLengtheningSpeed at
    random speeds (|err| < 1e-6 m/s). Moment arms about the other leg's joints, the pelvis
    coordinates and the exoskeleton coordinates are zero in exogait (to 1e-12 m: round-off, the
    paths are evaluated in world coordinates; OpenSim's path points on one
    leg and the pelvis cannot depend on them); OpenSim's are checked for the pelvis tilt."""
    osm = osim_full
    rng = np.random.default_rng(4)
    qs = _path_states(osm, rng)
    qds = osim_random_qd(rng, len(qs))
    n_mus = len(osm.muscles)
    err_len = np.zeros(n_mus)
    err_arm = np.zeros(n_mus)
    err_vel = np.zeros(n_mus)
    for q, qd in zip(qs, qds, strict=True):
        osm.set(q, qd, stage="velocity")
        W = exo.eval(q, qd)
        for m, mus in enumerate(osm.muscles):
            side = m // 7
            err_len[m] = max(err_len[m], abs(W.lmt[m] - mus.getLength(osm.state)))
            err_vel[m] = max(err_vel[m], abs(W.dlmt[m] - mus.getLengtheningSpeed(osm.state)))
            for j in LEG[side]:
                r_os = mus.computeMomentArm(osm.state, osm.coords[j])
                err_arm[m] = max(err_arm[m], abs(-W.grad[m, j] - r_os))
            others = [j for j in range(N_DOF) if j not in LEG[side]]
            assert np.abs(W.grad[m, others]).max() < 1e-12, (m, W.grad[m])
    # OpenSim's moment arm about the pelvis tilt is zero too (spot check, one posture)
    for mus in osm.muscles:
        assert abs(mus.computeMomentArm(osm.state, osm.coords[2])) < 1e-9
    bad = {
        OSIM_MUSCLES[m]: (err_len[m], err_arm[m], err_vel[m])
        for m in range(n_mus)
        if err_len[m] >= 1e-6 or err_arm[m] >= 1e-6 or err_vel[m] >= 1e-6
    }
    assert not bad, bad


# ------------------------------------------------------------------------------------------------
# 3b. exoskeleton interaction, cable, contact and knee limits (generalised forces)
# ------------------------------------------------------------------------------------------------


def _osim_generalized_force(osm, osm_free, q, qd):
    """The generalised force of the forces ``osm`` applies (and ``osm_free`` does not), exogait
    order: Q = M (u'_osm - u'_free) at the same (q, q')."""
    osm.set(q, qd, stage="acceleration")
    a_on = osm.udot()
    osm_free.set(q, qd, stage="acceleration")
    return osm.mass_matrix() @ (a_on - osm_free.udot())


@pytest.fixture(scope="module")
def osim_interaction(exported_osim):
    return _OsimModel(exported_osim, applies_force=False, only=INTERACTION)


def test_osim_interaction_torque(osim_interaction, osim_free, exo):
    """The exported interaction (a BushingForce with only rotational stiffness and damping about
    z) applies exactly eq. (30): Q[hip] = tau_int, Q[exo] = -tau_int, tau_int = k_int (q_e - q_h)
    + d_int (q_e' - q_h'), zero elsewhere, at 120 random (q, q') with deflections ~0.1 rad and
    ~0.3 rad/s: ||Q - Q_os|| / ||Q_os|| < 1e-9."""
    md = exo.model
    rng = np.random.default_rng(6)
    qs = osim_random_q(osim_free, rng, N_STATES)
    qds = osim_random_qd(rng, N_STATES)
    worst = 0.0
    for q, qd in zip(qs, qds, strict=True):
        q_os = _osim_generalized_force(osim_interaction, osim_free, q, qd)
        W = exo.eval(q, qd)
        ours = np.zeros(N_DOF)
        for side in range(2):
            h, e = HIPS[side], EXO_COORDS[side]
            tau = md.k_int * (q[e] - q[h]) + md.d_int * (qd[e] - qd[h])
            assert W.tau_int[side] == pytest.approx(tau, rel=1e-12, abs=1e-9)
            ours[h] += tau
            ours[e] -= tau
        worst = max(worst, _rel(ours, q_os))
    assert worst < 1e-9, worst


@pytest.fixture(scope="module")
def osim_contact(exported_osim):
    return _OsimModel(exported_osim, applies_force=False, only=CONTACT)


def test_osim_contact_forces(osim_contact, osim_free, exo):
    """The exported HuntCrossleyForces (one per sphere, stiffness parameter chosen so that
    OpenSim's effective stiffness is the TOML's k) give exogait's contact forces (eqs. 31-32) as
    generalised forces: 120 random postures lowered so that the lowest sphere penetrates by
    0.5-8 mm, random speeds (0.3 m/s, 1 rad/s): ||Q_c - Q_c,os|| / ||Q_c,os|| < 1e-9, Q_c from
    exogait's per-sphere forces at its contact points (flat ground: p_y = -depth / 2). Both the
    saturated (|v| >= v_t) and the linear friction branch are exercised; where a sphere leaves
    the ground fast enough that F_N would pull, both give zero."""
    md = exo.model
    P = exo.P
    rng = np.random.default_rng(7)
    worst = 0.0
    n_friction_sat = n_friction_lin = n_loaded = 0
    for q in osim_random_q(osim_free, rng, N_STATES, tilt=0.3):
        W = exo.eval(q)
        low = min(_sphere_height(W, md, i) for i in range(4))
        q[1] -= low + rng.uniform(0.0005, 0.008)
        qd = rng.normal(0.0, 1.0, N_DOF)
        qd[:2] = rng.normal(0.0, 0.3, 2)
        q_os = _osim_generalized_force(osim_contact, osim_free, q, qd)
        W = exo.eval(q, qd)
        ours = np.zeros(N_DOF)
        for i in range(4):
            fn, ff, fx, fy, px, depth = W.grf[i]
            if depth > 0.0 and fn > 0.0:
                add_point_force(int(md.sphere_seg[i]), px, -0.5 * depth, fx, fy, P.parent,
                                P.coord, W.origin, ours)
                if abs(ff) >= md.contact[2] * fn * 0.999:
                    n_friction_sat += 1
                else:
                    n_friction_lin += 1
        if not ours.any():  # the spheres leave the ground fast: F_N clipped to 0 in both
            assert np.abs(q_os).max() < 1e-9
            continue
        n_loaded += 1
        worst = max(worst, _rel(ours, q_os))
    assert n_loaded > 60 and n_friction_lin > 10 and n_friction_sat > 10
    assert worst < 1e-9, worst


def _sphere_height(W, md, i):
    """Lowest point (y) of contact sphere i at the state of W."""
    s = int(md.sphere_seg[i])
    c, sn = np.cos(W.theta[s]), np.sin(W.theta[s])
    x, y = md.sphere_center[i]
    return W.origin[s, 1] + sn * x + c * y - md.sphere_radius[i]


@pytest.fixture(scope="module")
def osim_knee_limits(exported_osim):
    return _OsimModel(exported_osim, applies_force=False, only=KNEE_LIMITS)


def test_osim_knee_limits(osim_knee_limits, osim_free, exo):
    """The exported CoordinateLimitForces against exogait's knee-limit torques (D8): over knee
    angles from -130 to 10 deg, and densely inside and around the two 0.01 deg transition
    bands (where the smooth step blends the spring and the damper in), with random speeds,
    |err| < 1e-9 N m + 1e-9 |tau_os|; the torque is zero on every other coordinate.

    Until the seventeenth session exogait blended the spring in quadratically (a C1 join), so
    beyond the band its restoring torque was K transition / 2 = 0.01 N m smaller than
    OpenSim's, and inside the band its blends differed; this test skipped the band. Gaits
    that rest the stance knee on the -5 deg limit showed it in the OpenSim replay
    (tests/test_opensim_trajectory.py, docs/performance.md)."""
    lim = exo.model.knee_limit
    rng = np.random.default_rng(8)
    n_band = 2 * N_STATES
    qs = osim_random_q(osim_free, rng, N_STATES + n_band,
                       knee=(np.radians(-130.0), np.radians(10.0)))
    qds = osim_random_qd(rng, N_STATES + n_band)
    # the last n_band states: both knees within 1.5 transition widths of a limit, on either
    # side of it (the band itself, its edges and just beyond)
    for side in range(2):
        k = LEG[side][1]
        edge = rng.choice(lim[:2], n_band)
        qs[N_STATES:, k] = edge + rng.uniform(-1.5, 1.5, n_band) * lim[4]
    n_active = n_band_hits = 0
    for q, qd in zip(qs, qds, strict=True):
        q_os = _osim_generalized_force(osim_knee_limits, osim_free, q, qd)
        W = exo.eval(q, qd)
        for side in range(2):
            k = LEG[side][1]
            tau_os = q_os[k]
            assert abs(W.tau_limit[side] - tau_os) < 1e-9 + 1e-9 * abs(tau_os), (
                q[k], qd[k], W.tau_limit[side], tau_os)
            n_active += abs(tau_os) > 1.0
            depth = max(q[k] - lim[0], lim[1] - q[k])
            n_band_hits += 0.0 < depth < lim[4]
        others = [j for j in range(N_DOF) if j not in (4, 8)]
        assert np.abs(q_os[others]).max() < 1e-9 * max(1.0, np.abs(q_os).max())
    assert n_active > 20
    assert n_band_hits > 100  # the band is sampled


def test_osim_cable_path(osim_full, exo):
    """The exported cable (a PathActuator over motor, attachment and anchor) has exogait's length
    and moment arm: |L - L_os| < 1e-12 m, |dL/dq_e + r_os| < 1e-9 m at 120 random postures
    (OpenSim's moment arm is -dL/dq)."""
    osm = osim_full
    cables = [osm.model.getForceSet().get(f"cable_{s}") for s in "rl"]
    cables = [osim.PathActuator.safeDownCast(c) for c in cables]
    rng = np.random.default_rng(9)
    for q in osim_random_q(osm, rng, N_STATES):
        osm.set(q)
        W = exo.eval(q)
        for side, cab in enumerate(cables):
            assert abs(cab.getLength(osm.state) - W.cable_len[side]) < 1e-12
            r_os = cab.computeMomentArm(osm.state, osm.coords[EXO_COORDS[side]])
            assert abs(W.cable_arm[side] + r_os) < 1e-9, (W.cable_arm[side], r_os)


# ------------------------------------------------------------------------------------------------
# 4. Millard equilibrium muscle
# ------------------------------------------------------------------------------------------------


def test_osim_millard_properties(osim_full, exo):
    """The .osim muscles are elastic-tendon, damped Millard muscles with exogait's parameters:
    fibre damping 0.1 (= beta), v_max 10 l_opt/s, activation floor 0.01, and the same F_opt,
    l_opt, l_s, alpha_opt per muscle."""
    md = exo.model
    for m, mus in enumerate(osim_full.muscles):
        assert not mus.get_ignore_tendon_compliance()
        assert mus.get_fiber_damping() == md.fiber_damping == 0.1
        assert mus.get_minimum_activation() == md.a_min
        assert mus.getMaxContractionVelocity() * mus.getOptimalFiberLength() == pytest.approx(
            md.v_max[m], rel=1e-14
        )
        assert mus.getMaxIsometricForce() == md.f_opt[m]
        assert mus.getOptimalFiberLength() == md.l_opt[m]
        assert mus.getTendonSlackLength() == md.l_slack[m]
        assert mus.getPennationAngleAtOptimalFiberLength() == pytest.approx(
            md.alpha_opt[m], rel=1e-15
        )


def _millard_samples(osm, rng, n):
    """n random postures (all joints in range) with an independent activation U(0.01, 1) per
    muscle; zero speeds; OpenSim's equilibrateMuscles. Yields (a[14], l_MT[14], state-read
    dict) per sample."""
    for q in osim_random_q(osm, rng, n):
        a = rng.uniform(0.01, 1.0, len(osm.muscles))
        osm.set(q, None, stage="velocity")
        for m, mus in enumerate(osm.muscles):
            mus.setActivation(osm.state, a[m])
        osm.model.equilibrateMuscles(osm.state)
        osm.model.realizeDynamics(osm.state)
        yield q, a


def _os_read(mus, s):
    return dict(
        lmt=mus.getLength(s),
        lm=mus.getFiberLength(s),
        ft=mus.getTendonForce(s),
        fl=mus.getActiveForceLengthMultiplier(s),
        fpe=mus.getPassiveForceMultiplier(s),
        ca=mus.getCosPennationAngle(s),
        lt=mus.getTendonLength(s),
        kt=mus.getTendonStiffness(s),
        kf=mus.getFiberStiffnessAlongTendon(s),
        v=mus.getNormalizedFiberVelocity(s),
        act=mus.getActivation(s),
        lmin=mus.getMinimumFiberLength(),
    )


def _os_static_residuals(osm, a, lms):
    """OpenSim's static equilibrium residual F_max (a f_L + f_PE) cos(alpha) - F_T (N) and its
    tendon force at fibre lengths ``lms`` (each at least OpenSim's minimum), from OpenSim's own
    evaluation (setFiberLength, realizeDynamics)."""
    s = osm.state
    for mus, lm in zip(osm.muscles, lms, strict=True):
        mus.setFiberLength(s, lm)
    osm.model.realizeDynamics(s)
    res = np.empty(len(lms))
    ft = np.empty(len(lms))
    for m, mus in enumerate(osm.muscles):
        ft[m] = mus.getTendonForce(s)
        res[m] = (
            mus.getMaxIsometricForce()
            * (a[m] * mus.getActiveForceLengthMultiplier(s) + mus.getPassiveForceMultiplier(s))
            * mus.getCosPennationAngle(s)
            - ft[m]
        )
    return res, ft


def test_osim_millard_equilibrium(osim_full, exo):
    """Millard muscle at rest (u = 0, 60 random (posture, activation) samples x 14 muscles).

    What OpenSim's ``equilibrateMuscles`` solves: with zero path speed, Millard2012Equilibrium-
    Muscle::computeFiberEquilibrium takes the *static* branch (fibre and tendon velocity zero,
    f_V = 1, damping term beta v~ = 0), i.e. exactly exogait's ``static_equilibrium_fiber_length``
    equation a f_L + f_PE = f_T / cos(alpha); the fibre damping 0.1 plays no role at rest
    (checked: OpenSim's normalised fibre velocity afterwards is < 1e-6; measured 5e-8). Its
    Newton iteration stops once the force residual |F_M cos(alpha) - F_T| < tol = 1e-8 F_max,
    which limits the agreement with its *returned* state: measured up to 2.6e-5 N (9e-9 F_max)
    absolute and 1.9e-6 relative (a 7 N force), above the 1e-6 target; hence (c) and (d).

    Checks:

    (a) at OpenSim's fibre length, exogait's tendon length and cos(alpha) (1e-12), f_L, f_PE
        (1e-9) and tendon force (1e-9 F_max) equal OpenSim's -- geometry and curves, no solver
        (the 1e-9 allows for OpenSim's numerical inversion of its quintic-Bezier parameter;
        measured 1e-13);
    (b) exogait's equilibrium fibre length satisfies OpenSim's equation evaluated by OpenSim
        (setFiberLength, realizeDynamics, F_max (a f_L + f_PE) cos(alpha) - F_T): |residual| <
        3e-9 F_max (three curve terms at the 1e-9 of (a); exogait's bisection to 1e-14 m adds
        ~1e-12 F_max); measured 8e-13 F_max;
    (c) against OpenSim's returned equilibrium: |F_T - F_T,os| <= 1e-6 F_T,os + tol k_T / (k_T +
        k_M,AT), the second term being OpenSim's solver tolerance carried to the tendon force
        through the series stiffnesses (first order, k from OpenSim); fibre lengths to 1e-6 l_opt
        wherever the tendon carries force (F_T,os > 1e-3 F_max). With a slack tendon and a fibre
        below f_L's support (0.4441 l_opt) equilibrium does not determine the fibre length:
        OpenSim reports its minimum 0.4441 l_opt, exogait some length in the slack range, both
        with F_T = 0;
    (d) against OpenSim's equilibrium refined by one Newton step on OpenSim's own residual
        (finite-difference slope, step 1e-7 l_opt): relative tendon-force error < 1e-6 where
        F_T,os > 1e-3 F_max, and < 1e-4 N everywhere (measured ~1e-10 relative).
    """
    osm = osim_full
    md = exo.model
    P = exo.P
    out = np.zeros(11)
    rng = np.random.default_rng(5)
    s = osm.state
    n_mus = len(osm.muscles)
    err = dict.fromkeys(["a_ft", "a_curve", "b", "c_abs", "c_rel", "lm", "d_abs", "d_rel"], 0.0)
    n_checked = 0
    for _q, a in _millard_samples(osm, rng, 60):
        reads = [_os_read(mus, s) for mus in osm.muscles]
        lm_exo = np.empty(n_mus)
        ft_exo = np.empty(n_mus)
        for m, r in enumerate(reads):
            f_opt, l_opt, l_s, al = md.f_opt[m], md.l_opt[m], md.l_slack[m], md.alpha_opt[m]
            assert r["act"] == a[m]
            assert abs(r["v"]) < 1e-6  # static solution
            # (a) exogait at OpenSim's fibre length
            muscle_state(
                a[m],
                r["lm"],
                r["lmt"],
                f_opt,
                l_opt,
                l_s,
                al,
                md.fiber_damping,
                md.table_afl,
                md.table_fv,
                md.table_pfl,
                md.table_tfl,
                P.fv_max,
                0.0,
                out,
            )
            assert out[10] == r["lm"]  # not floored
            assert abs(out[3] - r["lt"]) < 1e-12 and abs(out[2] - r["ca"]) < 1e-12
            err["a_ft"] = max(err["a_ft"], abs(out[0] - r["ft"]) / f_opt)
            err["a_curve"] = max(err["a_curve"], abs(out[6] - r["fl"]), abs(out[8] - r["fpe"]))
            # (c) exogait's static equilibrium vs OpenSim's returned one
            lm = static_equilibrium_fiber_length(
                a[m], r["lmt"], l_opt, l_s, al, md.table_afl, md.table_pfl, md.table_tfl
            )
            muscle_state(
                a[m],
                lm,
                r["lmt"],
                f_opt,
                l_opt,
                l_s,
                al,
                md.fiber_damping,
                md.table_afl,
                md.table_fv,
                md.table_pfl,
                md.table_tfl,
                P.fv_max,
                0.0,
                out,
            )
            lm_exo[m] = lm
            ft_exo[m] = ft = out[0]
            k_series = r["kt"] / (r["kt"] + r["kf"]) if r["kt"] > 0.0 else 1.0
            allowed = 1e-6 * abs(r["ft"]) + 1e-8 * f_opt * abs(k_series)
            d = abs(ft - r["ft"])
            assert d <= allowed, (OSIM_MUSCLES[m], a[m], r, ft, lm)
            err["c_abs"] = max(err["c_abs"], d)
            if r["ft"] > 1e-3 * f_opt:
                err["c_rel"] = max(err["c_rel"], d / r["ft"])
                err["lm"] = max(err["lm"], abs(lm - r["lm"]) / l_opt)
                n_checked += 1
            else:
                assert d < 1e-4
        lmin = np.array([r["lmin"] for r in reads])
        # (b) exogait's solution in OpenSim's equations
        res, ft_os = _os_static_residuals(osm, a, np.maximum(lm_exo, lmin))
        for m in range(n_mus):
            if lm_exo[m] < lmin[m]:
                # slack tendon below f_L's support: OpenSim clamps; F_T = 0 in both
                assert ft_os[m] == 0.0 and ft_exo[m] < 1e-9
            else:
                err["b"] = max(err["b"], abs(res[m]) / md.f_opt[m])
        # (d) OpenSim's equilibrium polished by one Newton step on OpenSim's residual
        lm_os = np.array([r["lm"] for r in reads])
        dl = 1e-7 * md.l_opt
        r0, _ = _os_static_residuals(osm, a, lm_os)
        r1, _ = _os_static_residuals(osm, a, lm_os + dl)
        slope = (r1 - r0) / dl
        step = np.where(slope != 0.0, -r0 / np.where(slope != 0.0, slope, 1.0), 0.0)
        _, ft_ref = _os_static_residuals(osm, a, np.maximum(lm_os + step, lmin))
        d = np.abs(ft_exo - ft_ref)
        err["d_abs"] = max(err["d_abs"], d.max())
        loaded = ft_ref > 1e-3 * md.f_opt
        if loaded.any():
            err["d_rel"] = max(err["d_rel"], (d[loaded] / ft_ref[loaded]).max())
    assert n_checked > 300
    assert err["a_ft"] < 1e-9, err
    assert err["a_curve"] < 1e-9, err
    assert err["b"] < 3e-9, err
    assert err["lm"] < 1e-6, err
    assert err["d_rel"] < 1e-6, err
    assert err["d_abs"] < 1e-4, err
