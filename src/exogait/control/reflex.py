r"""Muscle reflex model: the paper's eqs. (1)-(8) (section 2.2.1), 29 parameters.

Conventions
-----------
Muscles, per leg, in this order (``TA`` .. ``ILI`` = 0 .. 6); right leg first, so the global
muscle index is ``side * 7 + m`` with ``side`` 0 = right, 1 = left.

Angles are in the reference (OpenSim, H0914) convention:

* ``q_UB`` is ``pelvis_tilt``: counter-clockwise positive seen from the right, i.e. **positive =
  trunk leaning backward**, negative = forward lean; ``dq_UB`` its rate (rad/s).
* ``q_knee`` is ``knee_angle``: **negative = flexion**, 0 = straight; ``dq_knee > 0`` means the knee
  is extending.

With these conventions the paper's eqs. (6)-(8) are used exactly as printed, and the reference
upper-body angle ``q0_UB`` is stored in the same convention: the Geyer-Herr value of 0.105 rad of
forward lean (D17) is ``q0_UB = -0.105``. Then HAM and GLU (eqs. 6, 7, stance) excite more
when the trunk pitches forward of ``q0_UB`` (``q_UB - q0_UB < 0``) and the stance ILI (eq. 8)
when it pitches backward.

Normalized quantities: ``l~ = l_M / l_opt`` (fiber length over optimal fiber length) and
``F~ = F_T / F_opt`` (tendon force over optimal, i.e. maximum isometric, force). All gains are
positive numbers; the equations carry the signs (decisions.md D17). The exception is the speed
trigger's two gains, which are signed (D67).

Equations
---------
``{x}_+ = max(x, 0)``; every excitation is finally clipped to ``[0, 1]``. Phases: ES early
stance, LS late stance, LO liftoff, SW early swing, LA landing (:mod:`exogait.control.phases`).

(1) ``TA  = {K_L_TA (l~_TA - l0_TA) - K_F_TA F~_SOL}_+`` in every phase.

(2) ``SOL = {K_F_SOL F~_SOL}_+`` in ES/LS/LO; 0 in SW/LA.

(3) ``GAS = {K_F_GAS F~_GAS}_+`` in ES/LS/LO; 0 in SW/LA.

(4) ``FEM = {C1_FEM + xi K_F1_FEM F~_FEM}_+`` in ES; ``{C1_FEM + xi K_F2_FEM F~_FEM}_+`` in LS;
    ``{C2_FEM}_+`` in LO/SW/LA.

(5) ``xi = 0`` when the knee is nearly straight, i.e. its flexion ``-q_knee`` is less than
    ``q_knee_threshold`` (a positive flexion angle, rad), **and** it is extending
    (``dq_knee > 0``); ``xi = 1`` otherwise. This is the Geyer-Herr intent (D10), written with
    explicit signs: the paper's formula is in the flexion-negative convention while its text calls
    flexion positive. At exactly the threshold flexion, ``xi = 1``. With ``fem_switch`` "angle"
    (after Song & Geyer 2015's position-based inhibition of the vasti; decisions.md D65) the
    velocity condition is dropped: ``xi = 0`` whenever the knee is nearly straight; with
    "angle_all" ``C1_FEM`` is dropped with it.

(6) ``HAM = {C_HAM - K_q_HAM (q_UB - q0_UB) - K_dq_HAM dq_UB}_+`` in ES/LS; 0 in LO/SW;
    ``{C_HAM + K_F_HAM F~_GLU}_+`` in LA (the paper feeds the GLU force to HAM here).

(7) ``GLU = {C_GLU - K_q_GLU (q_UB - q0_UB) - K_dq_GLU dq_UB}_+`` in ES/LS; 0 in LO;
    ``{K_F_GLU F~_GLU}_+`` in SW/LA.

(8) ``ILI = {C1_ILI + K_q1_ILI (q_UB - q0_UB) + K_dq1_ILI dq_UB}_+`` in ES/LS; ``C2_ILI`` in LO;
    ``{K_L1_ILI (l~_ILI - l0_ILI) - K_q2_ILI (q_UB - q0_UB) - K_dq2_ILI dq_UB
    - K_L2_ILI (l~_HAM - l0_HAM)}_+`` in SW/LA. The swing reference angle, ``q1_UB`` in the
    paper, is not one of the 29 parameters; ``q0_UB`` is used (decisions.md D11).

Neural delays (D18; the paper's equations have none): each feedback loop reads the sensor
vector recorded ``delay_steps[g]`` control steps ago, where the group ``g`` is

* ``DELAY_ANKLE`` (0): TA, SOL, GAS loops -- ``l~_TA``, ``F~_SOL``, ``F~_GAS`` (and ``l~_SOL``,
  read only by the ``gh2010_sol_length`` variant);
* ``DELAY_KNEE`` (1): FEM loop -- ``F~_FEM`` and the knee angle and rate used by ``xi``;
* ``DELAY_HIP`` (2): HAM, GLU, ILI loops -- ``q_UB``, ``dq_UB``, ``F~_GLU``, ``l~_ILI``,
  ``l~_HAM`` (and ``F~_HAM``, read only by the ``gh2010_swing`` variant's swing HAM law, the
  leg angles, centre-of-mass offset and speed read by the ``gh2010_placement`` variant's
  swing laws, and the leg load read by the ``gh2010_load_balance`` variant's stance laws; the
  centre-of-mass speed is also read by the ``gh2010_speed_trigger`` variant's stance and swing
  laws).

Variants (``excitations``' ``variant``): the paper's laws above (``paper``), Geyer & Herr's
stance reference and clipped swing ILI terms (``gh2010``), with their swing HAM law
(``gh2010_swing``), with a foot-placement swing law after Song & Geyer (2015) and its own
nine parameters (``gh2010_placement``, decisions.md D51), ``gh2010`` with those placement
terms added to its swing laws (``gh2010_plus_placement``, D52), that with a constant
push-off drive of SOL and GAS in late stance and liftoff (``gh2010_pushoff``, D53), that
with a stretch reflex of the soleus in stance and liftoff (``gh2010_sol_length``, D57; the
soleus length is read with the ankle delay), and that with the stance trunk feedback of HAM,
GLU and ILI multiplied by the leg's load (``gh2010_load_balance``, D59; the load is read with
the hip delay), and that with a response of the stance hip extensors and the swing ILI to the
centre of mass' forward speed once it leaves a dead band (``gh2010_speed_trigger``, D67; the
speed is read with the hip delay), and ``gh2010_load_balance`` with the vasti's own constant in
late stance (``gh2010_vasti_late``, D68), and ``gh2010_load_balance`` with the stance trunk
reference moved with the centre of mass' forward speed (``gh2010_speed_lean``, D70; the speed
is read with the hip delay), and that with the vasti's late-stance constant of
``gh2010_vasti_late`` too (``gh2010_speed_lean_vasti``, D70).

The gait phases themselves are used without delay.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from enum import IntEnum

import numpy as np
from numba import njit

from exogait.errors import ExogaitError
from exogait.model.loader import MUSCLES, SIDES

# --------------------------------------------------------------------------------------------
# Muscles and excitations
# --------------------------------------------------------------------------------------------
TA = MUSCLES.index("TA")
SOL = MUSCLES.index("SOL")
GAS = MUSCLES.index("GAS")
FEM = MUSCLES.index("FEM")
HAM = MUSCLES.index("HAM")
GLU = MUSCLES.index("GLU")
ILI = MUSCLES.index("ILI")
MUSCLE_NAMES: tuple[str, ...] = MUSCLES
N_MUSCLES_PER_LEG = len(MUSCLES)
N_EXCITATIONS = len(SIDES) * N_MUSCLES_PER_LEG
"""Length of the excitation vector: the right leg's muscles, then the left leg's (a muscle the
laws below do not name keeps the excitation it has: 0 unless written externally)."""

# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------
#: The paper's 29 reflex parameters (the vector ``w``), one row each, in array order:
#: (name, unit, initial value, lower bound, upper bound). Everything else is generated from
#: this table: the names, units, initial values and index constants here, the optimiser's
#: bounds (optimize/space.py) and the parameter files' comments (io/params.py). Initial values:
#: Geyer & Herr (2010) as in SCONE's GH2010 controller (decisions.md D17); bounds: the ranges of
#: SCONE's controller in the paper's sign convention (gains >= 0, the equations carry the signs;
#: a negative constant stimulation inhibits, {.}_+ clips the sum).
REFLEX_PARAMETERS: tuple[tuple[str, str, float, float, float], ...] = (
    ("K_L_TA", "1 (per normalized length)", 1.1, 0.0, 10.0),
    ("l0_TA", "1 (l_M/l_opt)", 0.71, 0.0, 2.0),
    ("K_F_TA", "1 (per normalized force)", 0.3, 0.0, 10.0),
    ("K_F_SOL", "1 (per normalized force)", 1.2, 0.0, 10.0),
    ("K_F_GAS", "1 (per normalized force)", 1.1, 0.0, 10.0),
    ("C1_FEM", "1 (excitation)", 0.09, -1.0, 1.0),
    ("K_F1_FEM", "1 (per normalized force)", 1.15, 0.0, 10.0),
    ("K_F2_FEM", "1 (per normalized force)", 1.15, 0.0, 10.0),
    ("C2_FEM", "1 (excitation)", 0.0, -1.0, 1.0),
    ("q_knee_threshold", "rad (knee flexion, positive)", math.radians(10.0), 0.0, 1.0),
    ("C_HAM", "1 (excitation)", 0.05, -1.0, 1.0),
    ("K_q_HAM", "1/rad", 1.91, 0.0, 10.0),
    ("K_dq_HAM", "s/rad", 0.25, 0.0, 10.0),
    ("K_F_HAM", "1 (per normalized force)", 0.65, 0.0, 10.0),
    ("C_GLU", "1 (excitation)", 0.05, -1.0, 1.0),
    ("K_q_GLU", "1/rad", 1.91, 0.0, 10.0),
    ("K_dq_GLU", "s/rad", 0.25, 0.0, 10.0),
    ("K_F_GLU", "1 (per normalized force)", 0.4, 0.0, 10.0),
    ("C1_ILI", "1 (excitation)", 0.05, -1.0, 1.0),
    ("K_q1_ILI", "1/rad", 1.91, 0.0, 10.0),
    ("K_dq1_ILI", "s/rad", 0.25, 0.0, 10.0),
    ("C2_ILI", "1 (excitation)", 0.25, -1.0, 1.0),
    ("K_L1_ILI", "1 (per normalized length)", 0.35, 0.0, 10.0),
    ("l0_ILI", "1 (l_M/l_opt)", 0.6, 0.0, 2.0),
    ("K_q2_ILI", "1/rad", 1.15, 0.0, 10.0),
    ("K_dq2_ILI", "s/rad", 0.25, 0.0, 10.0),
    ("K_L2_ILI", "1 (per normalized length)", 4.0, 0.0, 10.0),
    ("l0_HAM", "1 (l_M/l_opt)", 0.85, 0.0, 2.0),
    ("q0_UB", "rad (pelvis_tilt; negative = forward lean)", -0.105, -1.0, 1.0),
)
#: Parameters of the ``gh2010_placement`` variant's swing-leg laws (decisions.md D51), after
#: Song & Geyer (2015): the swing leg is driven toward a target leg angle
#: ``phi_tgt = phi0_SW + C_d_SW d + C_v_SW v`` (``d``: the centre of mass ahead of the stance
#: ankle, m; ``v``: its forward velocity, m/s). They follow the paper's 29 in ``w``; the other
#: variants do not read them. Same layout as :data:`REFLEX_PARAMETERS`. Initial values: the
#: defaults of Song's public controller (75 deg target from the backward horizontal = 0.26 rad
#: forward of vertical; 2 deg per m and per m/s; gains 1.0, 0.5, 1.0, 0.1, 2.0; 5 deg).
PLACEMENT_PARAMETERS: tuple[tuple[str, str, float, float, float], ...] = (
    ("phi0_SW", "rad (leg angle, forward of vertical)", 0.26, -0.5, 1.0),
    ("C_d_SW", "rad/m", 0.035, -5.0, 5.0),
    ("C_v_SW", "rad s/m", 0.035, -5.0, 5.0),
    ("K_p_ILI_SW", "1/rad", 1.0, 0.0, 10.0),
    ("K_d_ILI_SW", "s/rad", 0.5, 0.0, 10.0),
    ("K_p_GLU_SW", "1/rad", 1.0, 0.0, 10.0),
    ("K_d_GLU_SW", "s/rad", 0.1, 0.0, 10.0),
    ("K_p_HAM_SW", "1/rad", 2.0, 0.0, 10.0),
    ("dphi_HAM_SW", "rad (HAM starts this far before the target)", 0.087, -0.5, 0.5),
)
#: Parameters of the ``gh2010_pushoff`` variant (decisions.md D53): a constant excitation
#: added to the soleus' and the gastrocnemius' force feedback in late stance and liftoff, the
#: per-phase constant of SCONE's state-based reflex controllers (Ong et al. 2019) applied to
#: push-off. Zero (the initial value) is ``gh2010_plus_placement`` exactly.
PUSHOFF_PARAMETERS: tuple[tuple[str, str, float, float, float], ...] = (
    ("C_LS_SOL", "1 (excitation)", 0.0, -1.0, 1.0),
    ("C_LS_GAS", "1 (excitation)", 0.0, -1.0, 1.0),
)
#: Parameters of the ``gh2010_sol_length`` variant (decisions.md D57): a stretch reflex of the
#: soleus in stance and liftoff, ``K_L_SOL {l~_SOL - l0_SOL}_+``, added to its force feedback,
#: as the soleus length feedback of SCONE's two-state reflex controllers (Ong et al. 2019;
#: there KL 0.5 and L0 0.95 at the start). A gain of zero (the initial value) is
#: ``gh2010_plus_placement`` exactly; the offset's initial value is SCONE's.
SOL_LENGTH_PARAMETERS: tuple[tuple[str, str, float, float, float], ...] = (
    ("K_L_SOL", "1 (per normalized length)", 0.0, 0.0, 10.0),
    ("l0_SOL", "1 (l_M/l_opt)", 0.95, 0.0, 2.0),
)
PAPER_PARAM_NAMES: tuple[str, ...] = tuple(r[0] for r in REFLEX_PARAMETERS)
"""The paper's 29 reflex parameters, the first entries of ``w``."""
N_PAPER_PARAMS = len(REFLEX_PARAMETERS)
#: Parameters of the ``gh2010_speed_trigger`` variant (decisions.md D67): a response to the
#: forward speed of the centre of mass only once it leaves a dead band,
#: ``e = sign(v - v0_TR) {|v - v0_TR| - dv_TR}_+``, added to the stance hip extensors (HAM and
#: GLU: ``- K_EXT_TR e``, so a body slower than the band drives them more) and to the swing ILI
#: (``+ K_ILI_TR e``). Zero gains (the initial values) are ``gh2010_load_balance`` exactly. The
#: gains are signed so that the search, not this table, picks the direction.
TRIGGER_PARAMETERS: tuple[tuple[str, str, float, float, float], ...] = (
    ("K_EXT_TR", "1 (excitation per m/s)", 0.0, -10.0, 10.0),
    ("K_ILI_TR", "1 (excitation per m/s)", 0.0, -10.0, 10.0),
    ("v0_TR", "m/s (centre of the dead band)", 1.0, 0.0, 2.5),
    ("dv_TR", "m/s (half-width of the dead band)", 0.1, 0.0, 1.0),
)
#: Parameters of the ``gh2010_vasti_late`` variant (decisions.md D68): the vasti's constant in
#: late stance, ``C1_FEM + dC_LS_FEM``, apart from the one in early stance, where ``C1_FEM``
#: pre-activates the vasti for the landing. Zero (the initial value) is
#: ``gh2010_load_balance`` exactly.
VASTI_LATE_PARAMETERS: tuple[tuple[str, str, float, float, float], ...] = (
    ("dC_LS_FEM", "1 (excitation, added to C1_FEM in late stance)", 0.0, -1.0, 1.0),
)
#: Parameters of the ``gh2010_speed_lean`` variant (decisions.md D70): the stance trunk
#: reference moved with the forward speed of the centre of mass,
#: ``q_ref = stance_reference + K_V_UB (v - v0_UB)``: with ``K_V_UB > 0`` a walk faster than
#: ``v0_UB`` is held more upright, with ``K_V_UB < 0`` one slower is (and its hip extensors
#: driven harder); the search picks the sign.
#: Zero gain (the initial value) is ``gh2010_load_balance`` exactly.
SPEED_LEAN_PARAMETERS: tuple[tuple[str, str, float, float, float], ...] = (
    ("K_V_UB", "rad s/m (stance trunk reference per m/s, + = more upright when faster)", 0.0,
     -1.0, 1.0),
    ("v0_UB", "m/s (speed at which the reference is the fixed one)", 1.0, 0.0, 2.5),
)
#: Offsets of the initial posture (decisions.md D71; SCONE's ``initial_state_offset``): each
#: is added, in rad, to the initial value of one model coordinate (the pelvis tilt and each
#: leg's joint angles; the exoskeleton thigh follows its hip) before the height is set. Read by
#: every variant (zero, the initial value, is the fixed initial state of D16); searched only
#: when the scenario says ``search_initial_offsets = true``.
INITIAL_OFFSET_COORDINATES: tuple[str, ...] = (
    "q_UB", "r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle")
INITIAL_OFFSET_PARAMETERS: tuple[tuple[str, str, float, float, float], ...] = tuple(
    (f"offset_{c}", f"rad (added to the initial {c})", 0.0, -0.5, 0.5)
    for c in INITIAL_OFFSET_COORDINATES)
INITIAL_OFFSET_NAMES: tuple[str, ...] = tuple(r[0] for r in INITIAL_OFFSET_PARAMETERS)
PARAMETER_TABLES = (REFLEX_PARAMETERS, PLACEMENT_PARAMETERS, PUSHOFF_PARAMETERS,
                    SOL_LENGTH_PARAMETERS, TRIGGER_PARAMETERS, VASTI_LATE_PARAMETERS,
                    SPEED_LEAN_PARAMETERS, INITIAL_OFFSET_PARAMETERS)
"""The parameter tables in ``w`` order: the paper's, then each later variant's own."""
ALL_PARAMETERS = tuple(row for table in PARAMETER_TABLES for row in table)
N_PLACEMENT_PARAMS = N_PAPER_PARAMS + len(PLACEMENT_PARAMETERS)
"""Length of ``w`` before the push-off parameters (the paper's 29 and the placement 9)."""
PARAM_NAMES: tuple[str, ...] = tuple(r[0] for r in ALL_PARAMETERS)
"""Every reflex parameter (the vector ``w``), in array order: the paper's 29, then the
placement variants' (:data:`PLACEMENT_PARAMETERS`), then the push-off variant's
(:data:`PUSHOFF_PARAMETERS`), then the soleus stretch reflex's (:data:`SOL_LENGTH_PARAMETERS`),
then the speed trigger's (:data:`TRIGGER_PARAMETERS`), then the late-stance vasti constant's
(:data:`VASTI_LATE_PARAMETERS`), then the speed-dependent trunk reference's
(:data:`SPEED_LEAN_PARAMETERS`), then the initial posture's offsets
(:data:`INITIAL_OFFSET_PARAMETERS`, not reflex parameters but searched with them)."""
N_PARAMS = len(ALL_PARAMETERS)
PARAM_UNITS: dict[str, str] = {r[0]: r[1] for r in ALL_PARAMETERS}
"""Unit of each parameter (``1`` = dimensionless)."""
INITIAL_PARAMS: dict[str, float] = {r[0]: r[2] for r in ALL_PARAMETERS}
PARAM_BOUNDS: dict[str, tuple[float, float]] = {r[0]: (r[3], r[4]) for r in ALL_PARAMETERS}
"""Physiological search bounds of each parameter (the optimiser's box)."""
"""Initial parameters (decisions.md D17: Geyer-Herr values from SCONE's GH2010 controller).

``q_knee_threshold`` is 10 deg of flexion in rad; ``q0_UB = -0.105`` rad is 0.105 rad of
forward lean in the pelvis_tilt convention.
"""

# Indices into ``w`` for the numba kernel: Param.K_L_TA == 0, ... (generated from the table)
Param = IntEnum("Param", [(n.upper(), i) for i, n in enumerate(PARAM_NAMES)])

# --------------------------------------------------------------------------------------------
# Sensor vector layout
# --------------------------------------------------------------------------------------------
# Per-leg block offsets; the index of a leg sensor is ``side * N_LEG_SENSORS + offset``.
S_L_TA = 0
"""Offset: TA normalized fiber length l_M/l_opt."""
S_L_HAM = 1
"""Offset: HAM normalized fiber length l_M/l_opt."""
S_L_ILI = 2
"""Offset: ILI normalized fiber length l_M/l_opt."""
S_F_SOL = 3
"""Offset: SOL normalized tendon force F_T/F_opt."""
S_F_GAS = 4
"""Offset: GAS normalized tendon force F_T/F_opt."""
S_F_FEM = 5
"""Offset: FEM normalized tendon force F_T/F_opt."""
S_F_GLU = 6
"""Offset: GLU normalized tendon force F_T/F_opt."""
S_F_HAM = 7
"""Offset: HAM normalized tendon force F_T/F_opt (the gh2010_swing variant's swing HAM law)."""
S_Q_KNEE = 8
"""Offset: knee angle, rad, reference convention (negative = flexion)."""
S_DQ_KNEE = 9
"""Offset: knee angular velocity, rad/s (positive = extending)."""
S_PHI_LEG = 10
"""Offset: leg angle, rad: the hip-to-ankle line from the vertical, forward positive."""
S_DPHI_LEG = 11
"""Offset: leg angular velocity, rad/s (forward positive)."""
S_D_COM = 12
"""Offset: the whole-body centre of mass ahead of this leg's ankle, m (world x)."""
S_L_SOL = 13
"""Offset: SOL normalized fiber length l_M/l_opt (the gh2010_sol_length variant's stretch
reflex; after the others, so that the earlier offsets stay as they were)."""
S_LOAD = 14
"""Offset: the leg's load, |ground force on the foot| / body weight (the quantity the phase
machine compares with its threshold; the gh2010_load_balance variant's stance trunk laws;
last, so that the earlier offsets stay as they were)."""
N_LEG_SENSORS = 15
"""Number of sensors per leg."""
S_Q_UB = 2 * N_LEG_SENSORS
"""Global index: upper-body angle q_UB = pelvis_tilt, rad (positive = leaning backward)."""
S_DQ_UB = 2 * N_LEG_SENSORS + 1
"""Global index: upper-body angular velocity, rad/s."""
S_V_COM = 2 * N_LEG_SENSORS + 2
"""Global index: forward velocity of the whole-body centre of mass, m/s (world x)."""
N_SENSORS = 2 * N_LEG_SENSORS + 3
"""Length of the sensor vector ``s``."""

_LEG_SENSOR_NAMES = (
    "l_TA",
    "l_HAM",
    "l_ILI",
    "F_SOL",
    "F_GAS",
    "F_FEM",
    "F_GLU",
    "F_HAM",
    "q_knee",
    "dq_knee",
    "phi_leg",
    "dphi_leg",
    "d_COM",
    "l_SOL",
    "load",
)
SENSOR_NAMES: tuple[str, ...] = (
    tuple(f"r.{n}" for n in _LEG_SENSOR_NAMES)
    + tuple(f"l.{n}" for n in _LEG_SENSOR_NAMES)
    + ("q_UB", "dq_UB", "v_COM")
)
"""Readable name of each entry of the sensor vector (``r.`` right leg, ``l.`` left leg)."""

# Controller variants (``excitations``' ``variant``).
VARIANT_PAPER = 0
VARIANT_GH2010 = 1
VARIANT_GH2010_SWING = 2
VARIANT_GH2010_PLACEMENT = 3
VARIANT_GH2010_PLUS_PLACEMENT = 4
VARIANT_GH2010_PUSHOFF = 5
VARIANT_GH2010_SOL_LENGTH = 6
VARIANT_GH2010_LOAD_BALANCE = 7
VARIANT_GH2010_SPEED_TRIGGER = 8
VARIANT_GH2010_VASTI_LATE = 9
VARIANT_GH2010_SPEED_LEAN = 10
VARIANT_GH2010_SPEED_LEAN_VASTI = 11
VARIANTS = {"paper": VARIANT_PAPER, "gh2010": VARIANT_GH2010,
            "gh2010_swing": VARIANT_GH2010_SWING, "gh2010_placement": VARIANT_GH2010_PLACEMENT,
            "gh2010_plus_placement": VARIANT_GH2010_PLUS_PLACEMENT,
            "gh2010_pushoff": VARIANT_GH2010_PUSHOFF,
            "gh2010_sol_length": VARIANT_GH2010_SOL_LENGTH,
            "gh2010_load_balance": VARIANT_GH2010_LOAD_BALANCE,
            "gh2010_speed_trigger": VARIANT_GH2010_SPEED_TRIGGER,
            "gh2010_vasti_late": VARIANT_GH2010_VASTI_LATE,
            "gh2010_speed_lean": VARIANT_GH2010_SPEED_LEAN,
            "gh2010_speed_lean_vasti": VARIANT_GH2010_SPEED_LEAN_VASTI}

# The vasti's force-feedback switch xi (``excitations``' ``fem_switch``; decisions.md D65).
FEM_SWITCH_PAPER = 0
FEM_SWITCH_ANGLE = 1
FEM_SWITCH_ANGLE_ALL = 2
FEM_SWITCHES = {"paper": FEM_SWITCH_PAPER, "angle": FEM_SWITCH_ANGLE,
                "angle_all": FEM_SWITCH_ANGLE_ALL}

#: the paper's parameters that only the swing laws replaced by ``gh2010_placement`` read
_REPLACED_BY_PLACEMENT = ("K_F_HAM", "K_F_GLU", "K_L1_ILI", "l0_ILI", "K_q2_ILI", "K_dq2_ILI",
                          "K_L2_ILI", "l0_HAM", "q0_UB")


def variant_param_names(variant: str) -> tuple[str, ...]:
    """The parameters a controller variant reads (the optimiser searches only these).

    Parameters
    ----------
    variant : str
        A key of :data:`VARIANTS`.

    Returns
    -------
    tuple of str
        In :data:`PARAM_NAMES` order: the paper's 29 for ``paper``, ``gh2010`` and
        ``gh2010_swing``; for ``gh2010_placement`` the 20 its laws still read, then its own 9;
        the 38 of those two tables for ``gh2010_plus_placement``; those 38 and the push-off
        table for ``gh2010_pushoff``; those 38 and the soleus stretch table for
        ``gh2010_sol_length``; the 38 for ``gh2010_load_balance``, which has no parameters of
        its own; those 38 and the trigger table for ``gh2010_speed_trigger``; those 38 and the
        late-stance vasti constant for ``gh2010_vasti_late``; those 38 and the speed-dependent
        trunk reference's two for ``gh2010_speed_lean``; those 38, the vasti constant and the
        two for ``gh2010_speed_lean_vasti``.
    """
    if variant not in VARIANTS:
        raise ValueError(f"unknown controller variant {variant!r}")
    if VARIANTS[variant] == VARIANT_GH2010_PUSHOFF:
        return PARAM_NAMES[:N_PLACEMENT_PARAMS] + tuple(r[0] for r in PUSHOFF_PARAMETERS)
    if VARIANTS[variant] == VARIANT_GH2010_SOL_LENGTH:
        return PARAM_NAMES[:N_PLACEMENT_PARAMS] + tuple(r[0] for r in SOL_LENGTH_PARAMETERS)
    if VARIANTS[variant] == VARIANT_GH2010_SPEED_TRIGGER:
        return PARAM_NAMES[:N_PLACEMENT_PARAMS] + tuple(r[0] for r in TRIGGER_PARAMETERS)
    if VARIANTS[variant] == VARIANT_GH2010_VASTI_LATE:
        return PARAM_NAMES[:N_PLACEMENT_PARAMS] + tuple(r[0] for r in VASTI_LATE_PARAMETERS)
    if VARIANTS[variant] == VARIANT_GH2010_SPEED_LEAN:
        return PARAM_NAMES[:N_PLACEMENT_PARAMS] + tuple(r[0] for r in SPEED_LEAN_PARAMETERS)
    if VARIANTS[variant] == VARIANT_GH2010_SPEED_LEAN_VASTI:
        return PARAM_NAMES[:N_PLACEMENT_PARAMS] + tuple(
            r[0] for r in VASTI_LATE_PARAMETERS + SPEED_LEAN_PARAMETERS)
    if VARIANTS[variant] in (VARIANT_GH2010_PLUS_PLACEMENT, VARIANT_GH2010_LOAD_BALANCE):
        return PARAM_NAMES[:N_PLACEMENT_PARAMS]
    if VARIANTS[variant] != VARIANT_GH2010_PLACEMENT:
        return PAPER_PARAM_NAMES
    return tuple(n for n in PARAM_NAMES[:N_PLACEMENT_PARAMS] if n not in _REPLACED_BY_PLACEMENT)
GH2010_STANCE_REFERENCE = -0.105
"""SCONE's GH2010 stance trunk reference, rad (pelvis_tilt; 0.105 rad forward lean)."""

# Delay groups (indices into ``delay_steps``).
DELAY_ANKLE = 0
DELAY_KNEE = 1
DELAY_HIP = 2
N_DELAY_GROUPS = 3
DEFAULT_DELAYS_S: tuple[float, float, float] = (0.020, 0.010, 0.005)
"""Geyer-Herr neural delays, s: ankle, knee, hip/trunk loops (decisions.md D18)."""


def leg_sensor(side: int, offset: int) -> int:
    """Index in the sensor vector of a per-leg sensor.

    Parameters
    ----------
    side : int
        0 = right, 1 = left.
    offset : int
        One of the ``S_*`` per-leg offsets (``S_L_TA`` .. ``S_L_SOL``).

    Returns
    -------
    int
        ``side * N_LEG_SENSORS + offset``.
    """
    if side not in (0, 1) or not 0 <= offset < N_LEG_SENSORS:
        raise ValueError(f"bad leg sensor (side={side}, offset={offset})")
    return side * N_LEG_SENSORS + offset


# --------------------------------------------------------------------------------------------
# Parameters <-> array
# --------------------------------------------------------------------------------------------
def params_to_array(d: Mapping[str, float]) -> np.ndarray:
    """Convert a parameter mapping to the ``w`` vector in :data:`PARAM_NAMES` order.

    Parameters
    ----------
    d : Mapping[str, float]
        The paper's 29 names (:data:`PAPER_PARAM_NAMES`), each with a finite number, and any of
        the later variants' (:data:`PLACEMENT_PARAMETERS`, :data:`PUSHOFF_PARAMETERS`,
        :data:`SOL_LENGTH_PARAMETERS`, :data:`TRIGGER_PARAMETERS`,
        :data:`VASTI_LATE_PARAMETERS`, :data:`SPEED_LEAN_PARAMETERS`,
        :data:`INITIAL_OFFSET_PARAMETERS`); one of
        those left out takes its initial value, so a parameter set of the other variants reads
        unchanged.

    Returns
    -------
    numpy.ndarray
        float64 array of shape (N_PARAMS,).

    Raises
    ------
    ExogaitError
        On an unknown or missing name, or a non-numeric or non-finite value.
    """
    unknown = sorted(set(d) - set(PARAM_NAMES))
    if unknown:
        raise ExogaitError(f"reflex parameters: unknown name(s): {', '.join(unknown)}")
    missing = [n for n in PAPER_PARAM_NAMES if n not in d]
    if missing:
        raise ExogaitError(f"reflex parameters: missing name(s): {', '.join(missing)}")
    w = np.empty(N_PARAMS, dtype=np.float64)
    for i, name in enumerate(PARAM_NAMES):
        value = d.get(name, INITIAL_PARAMS[name])
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ExogaitError(f"reflex parameters: {name} = {value!r} is not a number") from None
        if not math.isfinite(x):
            raise ExogaitError(f"reflex parameters: {name} = {value!r} is not finite")
        w[i] = x
    return w


COMPLETABLE_LENGTHS: tuple[int, ...] = tuple(
    sum(len(t) for t in PARAMETER_TABLES[:k]) for k in range(1, len(PARAMETER_TABLES) + 1))
"""Lengths of a ``w`` vector :func:`complete_params` accepts: the paper's 29, with the placement
parameters (38, the records before the push-off variant), with the push-off parameters (40, the
records before the soleus stretch reflex), with the soleus stretch reflex's (42, the records
before the speed trigger), with the speed trigger's (46, the records before the late-stance
vasti constant), with the late-stance vasti constant (47, the records before the speed-dependent
trunk reference), with the trunk reference's (49, the records before the initial offsets), and
all of them."""


def complete_params(w: Sequence[float] | np.ndarray) -> np.ndarray:
    """A ``w`` vector of one of the lengths :data:`COMPLETABLE_LENGTHS` extended with the later
    tables' initial values (a vector of all :data:`N_PARAMS` is returned as a copy)."""
    w = np.asarray(w, dtype=np.float64)
    if w.ndim != 1 or w.shape[0] not in COMPLETABLE_LENGTHS:
        raise ValueError(f"expected {', '.join(map(str, COMPLETABLE_LENGTHS))} reflex "
                         f"parameters, got shape {w.shape}")
    return np.concatenate([w, [r[2] for r in ALL_PARAMETERS[w.shape[0]:]]])


def array_to_params(w: Sequence[float] | np.ndarray) -> dict[str, float]:
    """Convert a ``w`` vector (:data:`PARAM_NAMES` order; a shorter one of
    :data:`COMPLETABLE_LENGTHS` is extended by :func:`complete_params`) to a name -> value dict."""
    w = complete_params(w)
    return {name: float(w[i]) for i, name in enumerate(PARAM_NAMES)}


# --------------------------------------------------------------------------------------------
# Sensor history (ring buffer)
# --------------------------------------------------------------------------------------------
def delay_steps_from_seconds(
    delays_s: Sequence[float] = DEFAULT_DELAYS_S, dt_control: float = 0.005
) -> np.ndarray:
    """Convert per-group delays in seconds to whole control steps (rounded to nearest).

    Parameters
    ----------
    delays_s : sequence of 3 float
        Ankle, knee, hip/trunk delays, s (default: :data:`DEFAULT_DELAYS_S`).
    dt_control : float
        Control step, s (paper: 5 ms).

    Returns
    -------
    numpy.ndarray
        int64 array of shape (3,).
    """
    if len(delays_s) != N_DELAY_GROUPS:
        raise ValueError(f"expected {N_DELAY_GROUPS} delays, got {len(delays_s)}")
    if not dt_control > 0.0:
        raise ValueError(f"dt_control must be positive, got {dt_control}")
    steps = np.empty(N_DELAY_GROUPS, dtype=np.int64)
    for i, d in enumerate(delays_s):
        if not (math.isfinite(d) and d >= 0.0):
            raise ValueError(f"delay must be finite and >= 0, got {d}")
        steps[i] = int(round(d / dt_control))
    return steps


def new_history(s0: np.ndarray, delay_steps: Sequence[int] | np.ndarray) -> tuple[np.ndarray, int]:
    """Allocate a sensor ring buffer long enough for ``delay_steps``, filled with ``s0``.

    Parameters
    ----------
    s0 : numpy.ndarray
        Initial sensor vector, shape (N_SENSORS,); it stands for all the (unknown) past.
    delay_steps : sequence of 3 int
        Delays in control steps (see :func:`excitations`).

    Returns
    -------
    hist : numpy.ndarray
        float64 array of shape (max(delay_steps) + 1, N_SENSORS).
    head : int
        Index of the newest row (0).
    """
    s0 = np.asarray(s0, dtype=np.float64)
    if s0.shape != (N_SENSORS,):
        raise ValueError(f"sensor vector must have shape ({N_SENSORS},), got {s0.shape}")
    n_hist = int(max(int(k) for k in delay_steps)) + 1
    hist = np.empty((n_hist, N_SENSORS), dtype=np.float64)
    hist[:] = s0
    return hist, 0


@njit(cache=True, nogil=True, _nrt=False)
def push_sensors(hist: np.ndarray, head: int, s: np.ndarray) -> int:
    """Record a new sensor vector in the ring buffer; return the new head index.

    Parameters
    ----------
    hist : numpy.ndarray
        float64 array (n_hist, N_SENSORS), modified in place.
    head : int
        Index of the current newest row.
    s : numpy.ndarray
        New sensor vector, shape (N_SENSORS,).

    Returns
    -------
    int
        ``(head + 1) % n_hist``, the row now holding ``s``.
    """
    n = hist.shape[0]
    new = head + 1
    if new >= n:
        new = 0
    for j in range(hist.shape[1]):
        hist[new, j] = s[j]
    return new


# --------------------------------------------------------------------------------------------
# Kernel
# --------------------------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _pos(x: float) -> float:
    """The paper's ``{x}_+``."""
    return x if x > 0.0 else 0.0


@njit(cache=True, inline="always")
def _clip01(x: float) -> float:
    """Clip to [0, 1] (NaN passes through)."""
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@njit(cache=True, nogil=True, inline="always")
def _stance_trunk(c, k_q, k_dq, dev, dq, load, scaled):
    """A stance trunk law ``{c - k_q dev - k_dq dq}_+``, its feedback times ``load`` when
    ``scaled`` (variant 7, D59); the unscaled form is the other variants' own expression."""
    if scaled:
        return _pos(c - load * (k_q * dev + k_dq * dq))
    return _pos(c - k_q * dev - k_dq * dq)


@njit(cache=True, nogil=True, _nrt=False)
def excitations(
    w: np.ndarray,
    phases: np.ndarray,
    hist: np.ndarray,
    head: int,
    delay_steps: np.ndarray,
    out: np.ndarray,
    variant: int = 0,
    stance_reference: float = -0.105,
    fem_switch: int = 0,
) -> None:
    """Muscle excitations of both legs from the reflex laws, eqs. (1)-(8).

    Allocates nothing; meant to be called once per control step.

    Parameters
    ----------
    w : numpy.ndarray
        float64 (N_PARAMS,), the reflex parameters in :data:`PARAM_NAMES` order.
    phases : numpy.ndarray
        int64 (2,), gait phase of the right and left leg (0..4, see
        :mod:`exogait.control.phases`).
    hist : numpy.ndarray
        float64 (n_hist, N_SENSORS), ring buffer of sensor vectors, one row per control step.
    head : int
        Row of ``hist`` holding the newest sensor vector.
    delay_steps : numpy.ndarray
        int64 (3,), delays in control steps of the ankle (TA, SOL, GAS), knee (FEM, incl. the
        knee angle of ``xi``) and hip/trunk (HAM, GLU, ILI) loops; a loop with delay ``k`` reads
        row ``head - k`` (mod n_hist). All zeros gives the paper's equations. Each must be in
        ``[0, n_hist - 1]``.
    out : numpy.ndarray
        float64 (14,), written in place: excitations in [0, 1], right TA..ILI then left TA..ILI.
    variant : int
        :data:`VARIANT_PAPER` (0, default): the paper's laws. :data:`VARIANT_GH2010` (1): as
        Geyer & Herr (2010) and SCONE's GH2010 controller, the stance trunk laws (HAM, GLU,
        ILI in ES/LS) use the fixed ``stance_reference`` and only the swing ILI law uses
        ``q0_UB``; and each length feedback of the swing ILI law is clipped on its own
        (``K_L1 {l_ILI - l0_ILI}_+ - K_L2 {l_HAM - l0_HAM}_+``), so a HAM shorter than its
        offset no longer excites ILI. :data:`VARIANT_GH2010_SWING` (2): as 1, and the swing HAM
        law is Geyer & Herr's and SCONE's positive feedback of HAM's own force,
        ``{K_F_HAM F~_HAM}_+``, in early swing and landing (the paper: 0 in early swing,
        ``C_HAM + K_F_HAM F~_GLU`` in landing), so a leg swinging forward stretches HAM and
        HAM brakes it (decisions.md D49). :data:`VARIANT_GH2010_PLACEMENT` (3): as 2, and in
        early swing and landing ILI, GLU and HAM steer the leg angle ``phi`` to the target
        ``phi_tgt = phi0_SW + C_d_SW d + C_v_SW v`` (``d``: the centre of mass ahead of the
        other leg's ankle; ``v``: its forward velocity), with ``e = phi - phi_tgt``:
        ``ILI = {-K_p_ILI_SW e - K_d_ILI_SW dphi}_+``, ``GLU = {K_p_GLU_SW e + K_d_GLU_SW
        dphi}_+``, ``HAM = {K_p_HAM_SW (e + dphi_HAM_SW)}_+`` (decisions.md D51).
        :data:`VARIANT_GH2010_PLUS_PLACEMENT` (4): as 1 (``gh2010``), with those three terms
        added inside its swing ILI, GLU and HAM laws (HAM: in early swing, where gh2010 has
        none, and in landing), so that zero placement gains give ``gh2010`` exactly (D52).
        :data:`VARIANT_GH2010_PUSHOFF` (5): as 4, with the constants ``C_LS_SOL`` and
        ``C_LS_GAS`` added inside the SOL and GAS laws in late stance and liftoff (D53).
        :data:`VARIANT_GH2010_SOL_LENGTH` (6): as 4, with the soleus stretch reflex
        ``K_L_SOL {l~_SOL - l0_SOL}_+`` added inside the SOL law in stance and liftoff (D57).
        :data:`VARIANT_GH2010_LOAD_BALANCE` (7): as 4, with the trunk feedback of the stance
        HAM, GLU and ILI laws (early and late stance; not their constants) multiplied by the
        leg's load ``L`` (sensor ``S_LOAD``, read with the hip delay), e.g. ``HAM = {C_HAM -
        L (K_q_HAM (q_UB - q_ref) + K_dq_HAM dq_UB)}_+``: a leg balances the trunk in
        proportion to the weight it carries (after Song & Geyer 2015; D59).
        :data:`VARIANT_GH2010_SPEED_TRIGGER` (8): as 7, with the forward speed of the centre
        of mass outside a dead band, ``e = sign(v - v0_TR) {|v - v0_TR| - dv_TR}_+`` (sensor
        ``S_V_COM``, read with the hip delay), added inside the stance HAM and GLU laws
        (``- K_EXT_TR e``, beside their constants) and the swing ILI law (``+ K_ILI_TR e``, in
        early swing and landing): a response that is silent while the walk keeps its speed
        (D67). :data:`VARIANT_GH2010_VASTI_LATE` (9): as 7, with the vasti's constant in late
        stance ``C1_FEM + dC_LS_FEM`` (early stance keeps ``C1_FEM``), so that the constant that
        pre-activates the vasti for the landing need not hold them on through mid-stance (D68).
        :data:`VARIANT_GH2010_SPEED_LEAN` (10): as 7, with the stance trunk reference
        ``stance_reference + K_V_UB (v - v0_UB)`` (``v``: sensor ``S_V_COM``, read with the hip
        delay): with ``K_V_UB > 0`` the trunk is held more upright when the walk is faster than
        ``v0_UB``, with ``K_V_UB < 0`` (the sign the searches kept) when it is slower (D70).
        :data:`VARIANT_GH2010_SPEED_LEAN_VASTI` (11): 10 and 9 together, the moved stance
        reference and the vasti's late-stance constant (D70).
    stance_reference : float
        Stance trunk reference, rad (pelvis_tilt convention), for ``variant`` 1 to 11.
    fem_switch : int
        :data:`FEM_SWITCH_PAPER` (0, default): eq. (5), the FEM force feedback is off while the
        knee is nearly straight (flexion below ``q_knee_threshold``) *and* extending.
        :data:`FEM_SWITCH_ANGLE` (1): off whenever the knee is nearly straight, whatever its
        velocity (after Song & Geyer 2015, who inhibit the vasti by how straight the knee is;
        decisions.md D65). In both the constant ``C1_FEM`` stays on.
        :data:`FEM_SWITCH_ANGLE_ALL` (2): as 1, and the constant goes off with the feedback, so
        the vasti are silent in stance while the knee is nearly straight (Song & Geyer's
        inhibition subtracts from the vasti's whole drive). Any variant.

    Raises
    ------
    ValueError
        If a delay is out of range, ``head`` is out of range, a phase is not 0..4 or
        ``fem_switch`` is not a value of :data:`FEM_SWITCHES`.
    """
    n_hist = hist.shape[0]
    if head < 0 or head >= n_hist:
        raise ValueError("excitations: head out of range")
    for g in range(3):
        if delay_steps[g] < 0 or delay_steps[g] >= n_hist:
            raise ValueError("excitations: delay_steps must be in [0, n_hist - 1]")
    if fem_switch < FEM_SWITCH_PAPER or fem_switch > FEM_SWITCH_ANGLE_ALL:
        raise ValueError("excitations: fem_switch must be one of FEM_SWITCHES' values")
    ra = head - delay_steps[0]
    if ra < 0:
        ra += n_hist
    rk = head - delay_steps[1]
    if rk < 0:
        rk += n_hist
    rh = head - delay_steps[2]
    if rh < 0:
        rh += n_hist

    q0 = w[Param.Q0_UB]
    # Trunk sensors (hip/trunk delay group).
    q_ub = hist[rh, S_Q_UB]
    dq_ub = hist[rh, S_DQ_UB]
    dev = q_ub - q0
    # the stance trunk laws' deviation (the same as dev in the paper's controller)
    speed_lean = variant == VARIANT_GH2010_SPEED_LEAN or variant == VARIANT_GH2010_SPEED_LEAN_VASTI
    ref_st = stance_reference
    if speed_lean:
        # variants 10, 11: the stance reference moved with the body's speed (D70)
        ref_st += w[Param.K_V_UB] * (hist[rh, S_V_COM] - w[Param.V0_UB])
    dev_st = dev if variant == VARIANT_PAPER else q_ub - ref_st
    # variant 7: the stance trunk feedback scaled by the leg's load (D59); the other variants
    # keep their own expressions, so that their results stay bit for bit
    scaled = (variant == VARIANT_GH2010_LOAD_BALANCE or variant == VARIANT_GH2010_SPEED_TRIGGER
              or variant == VARIANT_GH2010_VASTI_LATE or speed_lean)
    # variant 8: the speed error outside the dead band (D67); zero for the other variants
    trigger = variant == VARIANT_GH2010_SPEED_TRIGGER
    e_tr = 0.0
    if trigger:
        e_v = hist[rh, S_V_COM] - w[Param.V0_TR]
        e_tr = _pos(abs(e_v) - w[Param.DV_TR])
        if e_v < 0.0:
            e_tr = -e_tr

    for side in range(2):
        ph = phases[side]
        if ph < 0 or ph > 4:
            raise ValueError("excitations: phase must be 0..4")
        b = side * N_LEG_SENSORS
        o = side * N_MUSCLES_PER_LEG
        stance = ph <= 1  # EARLY_STANCE or LATE_STANCE

        # Ankle loops.
        l_ta = hist[ra, b + S_L_TA]
        f_sol = hist[ra, b + S_F_SOL]
        f_gas = hist[ra, b + S_F_GAS]
        # Knee loop.
        f_fem = hist[rk, b + S_F_FEM]
        q_knee = hist[rk, b + S_Q_KNEE]
        dq_knee = hist[rk, b + S_DQ_KNEE]
        # Hip loops.
        f_glu = hist[rh, b + S_F_GLU]
        l_ili = hist[rh, b + S_L_ILI]
        l_ham = hist[rh, b + S_L_HAM]
        f_ham = hist[rh, b + S_F_HAM]
        load = hist[rh, b + S_LOAD]

        # (1) TA, every phase.
        u_ta = _pos(w[Param.K_L_TA] * (l_ta - w[Param.L0_TA]) - w[Param.K_F_TA] * f_sol)

        # (2), (3) SOL, GAS: stance phases incl. liftoff.
        if ph <= 2:
            # variant 5: a constant push-off drive in late stance and liftoff (D53)
            c_sol = c_gas = 0.0
            if variant == VARIANT_GH2010_PUSHOFF and ph >= 1:
                c_sol = w[Param.C_LS_SOL]
                c_gas = w[Param.C_LS_GAS]
            # variant 6: the soleus' stretch reflex, clipped on its own (D57)
            if variant == VARIANT_GH2010_SOL_LENGTH:
                c_sol = w[Param.K_L_SOL] * _pos(hist[ra, b + S_L_SOL] - w[Param.L0_SOL])
            u_sol = _pos(w[Param.K_F_SOL] * f_sol + c_sol)
            u_gas = _pos(w[Param.K_F_GAS] * f_gas + c_gas)
        else:
            u_sol = 0.0
            u_gas = 0.0

        # (4), (5) FEM.
        if stance:
            # xi = 0 iff knee flexion (-q_knee) < threshold and extending (dq_knee > 0); the
            # angle switch drops the velocity condition, so a knee resting straight (on its
            # limit) does not keep the vasti's positive feedback on (D65).
            if -q_knee < w[Param.Q_KNEE_THRESHOLD] and (dq_knee > 0.0
                                                         or fem_switch != FEM_SWITCH_PAPER):
                xi = 0.0
            else:
                xi = 1.0
            k_f = w[Param.K_F1_FEM] if ph == 0 else w[Param.K_F2_FEM]
            c1 = w[Param.C1_FEM]
            if ph == 1 and (variant == VARIANT_GH2010_VASTI_LATE
                            or variant == VARIANT_GH2010_SPEED_LEAN_VASTI):
                c1 += w[Param.DC_LS_FEM]  # variants 9, 11: late stance's own constant (D68)
            if xi == 0.0 and fem_switch == FEM_SWITCH_ANGLE_ALL:
                c1 = 0.0
            u_fem = _pos(c1 + xi * k_f * f_fem)
        else:
            u_fem = _pos(w[Param.C2_FEM])

        # Swing-leg placement (variant 3): drive the leg toward the target angle, the stance
        # leg's centre-of-mass offset and the body's speed setting where the foot lands.
        # Variant 3 uses these terms as its swing laws; variants 4-11 add them to gh2010's
        # (zero gains: gh2010 exactly). They are zero outside swing and for variants 0-2.
        p_ham = 0.0
        p_glu = 0.0
        p_ili = 0.0
        if variant >= VARIANT_GH2010_PLACEMENT and ph >= 3:
            bo = (1 - side) * N_LEG_SENSORS
            target = (w[Param.PHI0_SW] + w[Param.C_D_SW] * hist[rh, bo + S_D_COM]
                      + w[Param.C_V_SW] * hist[rh, S_V_COM])
            phi_err = hist[rh, b + S_PHI_LEG] - target
            dphi = hist[rh, b + S_DPHI_LEG]
            p_ham = w[Param.K_P_HAM_SW] * (phi_err + w[Param.DPHI_HAM_SW])
            p_glu = w[Param.K_P_GLU_SW] * phi_err + w[Param.K_D_GLU_SW] * dphi
            p_ili = -w[Param.K_P_ILI_SW] * phi_err - w[Param.K_D_ILI_SW] * dphi
        if variant < VARIANT_GH2010_PLUS_PLACEMENT:
            add_ham = add_glu = add_ili = 0.0
        else:
            add_ham, add_glu, add_ili = p_ham, p_glu, p_ili
        # the stance extensors' constants, with variant 8's speed response beside them
        c_ham = w[Param.C_HAM]
        c_glu = w[Param.C_GLU]
        if trigger:
            add_ili += w[Param.K_ILI_TR] * e_tr  # read in early swing and landing only
            c_ham -= w[Param.K_EXT_TR] * e_tr
            c_glu -= w[Param.K_EXT_TR] * e_tr

        # (6) HAM.
        if stance:
            u_ham = _stance_trunk(c_ham, w[Param.K_Q_HAM], w[Param.K_DQ_HAM], dev_st,
                                  dq_ub, load, scaled)
        elif variant == VARIANT_GH2010_PLACEMENT:
            u_ham = _pos(p_ham)  # zero in liftoff
        elif variant == VARIANT_GH2010_SWING:
            u_ham = _pos(w[Param.K_F_HAM] * f_ham) if ph >= 3 else 0.0
        elif ph == 4:
            u_ham = _pos(w[Param.C_HAM] + w[Param.K_F_HAM] * f_glu + add_ham)
        else:
            u_ham = _pos(add_ham) if ph == 3 else 0.0

        # (7) GLU.
        if stance:
            u_glu = _stance_trunk(c_glu, w[Param.K_Q_GLU], w[Param.K_DQ_GLU], dev_st,
                                  dq_ub, load, scaled)
        elif ph == 2:
            u_glu = 0.0
        elif variant == VARIANT_GH2010_PLACEMENT:
            u_glu = _pos(p_glu)
        else:
            u_glu = _pos(w[Param.K_F_GLU] * f_glu + add_glu)

        # (8) ILI (swing reference angle = q0_UB, decisions.md D11).
        if stance:
            # ILI acts the other way: negated gains (negation is exact, so the sum is as before)
            u_ili = _stance_trunk(w[Param.C1_ILI], -w[Param.K_Q1_ILI], -w[Param.K_DQ1_ILI],
                                  dev_st, dq_ub, load, scaled)
        elif ph == 2:
            u_ili = w[Param.C2_ILI]
        elif variant == VARIANT_GH2010_PLACEMENT:
            u_ili = _pos(p_ili)
        elif variant != VARIANT_PAPER:
            u_ili = _pos(
                w[Param.K_L1_ILI] * _pos(l_ili - w[Param.L0_ILI])
                - w[Param.K_Q2_ILI] * dev
                - w[Param.K_DQ2_ILI] * dq_ub
                - w[Param.K_L2_ILI] * _pos(l_ham - w[Param.L0_HAM])
                + add_ili
            )
        else:
            u_ili = _pos(
                w[Param.K_L1_ILI] * (l_ili - w[Param.L0_ILI])
                - w[Param.K_Q2_ILI] * dev
                - w[Param.K_DQ2_ILI] * dq_ub
                - w[Param.K_L2_ILI] * (l_ham - w[Param.L0_HAM])
            )

        out[o + TA] = _clip01(u_ta)
        out[o + SOL] = _clip01(u_sol)
        out[o + GAS] = _clip01(u_gas)
        out[o + FEM] = _clip01(u_fem)
        out[o + HAM] = _clip01(u_ham)
        out[o + GLU] = _clip01(u_glu)
        out[o + ILI] = _clip01(u_ili)
