"""Named layouts of the compiled step's arrays: one table per concept, indices generated.

Each layout is an :class:`enum.IntEnum`, so the compiled kernels index arrays by name
(``d.counters[Counter.STEP]``) and numba folds the names to constants. Counts that depend on
the model (muscles, legs, contact spheres, coordinates) are not here: they come from the model
(:mod:`exogait.core.model`).
"""

from __future__ import annotations

from enum import IntEnum


class Status(IntEnum):
    """Outcome of :func:`exogait.core.step.step` (and the run's ``status``)."""

    RUNNING = 0
    DONE = 1  #: the requested control steps were taken
    FELL = 2  #: centre of mass below ``fall_fraction`` of its initial height
    NONFINITE = 3  #: a state entry became NaN or infinite
    SINGULAR = 4  #: the linear system of the step was not positive definite
    STALLED = 5  #: a leg made no heel strike for ``max_step_interval`` s (counted as a fall)
    OUT_OF_BOUNDS = 6  #: the centre of mass left physical bounds (a broken model or input)


#: physical bounds of the whole-body centre of mass: a state beyond them is a failed run, not
#: walking: height above the ground (m) and speed (m/s)
MAX_COM_HEIGHT_M = 2.0
MAX_COM_SPEED_M_S = 20.0


class Integrator(IntEnum):
    """Integration mode between control steps (docs/decisions.md D22)."""

    FAST = 0  #: semi-implicit Euler, interaction and contact linearly implicit
    PAPER = 1  #: RK4 with the interaction as implicit half-step kicks


class MuscleControl(IntEnum):
    """Who sets the 14 excitations each control step."""

    REFLEX = 0  #: the reflex controller, eqs. (1)-(8)
    EXTERNAL = 1  #: written from Python into ``data.excitation`` (held until changed)


class ExoControl(IntEnum):
    """Who sets the two cable forces each control step."""

    TRANSPARENT = 0  #: zero force
    PROFILE = 1  #: the built-in hip-extension profile
    EXTERNAL = 2  #: written from Python into ``data.cable_force`` (a user controller, an agent)
    SPLINE = 3  #: a hip torque profile of 4 parameters (peak torque, peak, rise, fall time)
    MUSCLE = 4  #: cable force proportional to a muscle's (delayed) activation


class Counter(IntEnum):
    """Integer bookkeeping of a run (``data.counters``)."""

    STEP = 0  #: control steps taken
    ROW = 1  #: recorded rows
    HEAD = 2  #: newest row of the sensor ring buffer
    BAD_INDEX = 3  #: the state entry that went non-finite
    STATUS = 4  #: last :class:`Status`
    STRIKES = 5  #: heel strikes of the right (bit 0) and left (bit 1) leg this control step


#: the run-level measures accumulated per control step: (name, unit, description); the
#: objective terms (exogait.optimize.objective) are computed from these sums
MEASURE_TABLE: tuple[tuple[str, str, str], ...] = (
    ("steps", "1", "control steps accumulated"),
    ("metabolic_energy_J", "J", "sum of the muscles' metabolic rate x dt_sim"),
    ("vel_sq_sum", "m2/s2", "sum of (v_COM,x - v_target)^2 (eq. 36)"),
    ("ankle_excess_sum_rad", "rad", "sum of ankle excursions beyond the limits (eq. 37)"),
    ("grf_excess_sum_bw", "BW", "sum of normal foot force above the threshold / BW (eq. 38)"),
    ("knee_limit_excess_sum_Nm", "N m", "sum of knee-limit torque beyond the free band"),
    ("x_com_start_m", "m", "COM x at the first control step"),
    ("com_height_start_m", "m", "COM height above the plane at the first control step"),
)
Measure = IntEnum("Measure", [(n.upper(), i) for i, (n, _, _) in enumerate(MEASURE_TABLE)])
Measure.__doc__ = "Index of each accumulated measure in ``data.measures`` (MEASURE_TABLE)."
MEASURE_NAMES: tuple[str, ...] = tuple(n for n, _, _ in MEASURE_TABLE)


class Com(IntEnum):
    """Whole-body centre of mass (``data.com``), evaluated at each control step."""

    X = 0  #: m
    Y = 1  #: m
    VX = 2  #: m/s
    VY = 3  #: m/s
    HEIGHT = 4  #: m, above the (sloped) ground plane


class Heat(IntEnum):
    """Parts of a muscle's metabolic rate (``data.metabolic_parts``; Wang et al. 2012), W."""

    ACTIVATION = 0  #: activation heat
    MAINTENANCE = 1  #: maintenance heat
    SHORTENING = 2  #: shortening heat
    WORK = 3  #: mechanical work rate of the contractile element (shortening only)


class MusOut(IntEnum):
    """Columns of the per-muscle outputs ``work.mus`` (muscle/hill.py muscle_state_pre)."""

    TENDON_FORCE = 0  #: N
    NORM_VELOCITY = 1  #: fibre velocity / v_max (1/s x l_opt units)
    COS_PENNATION = 2
    TENDON_LENGTH = 3  #: m
    CE_FORCE = 4  #: contractile-element force, N
    FIBER_FORCE = 5  #: N
    F_L = 6
    F_V = 7
    F_PE = 8
    NEWTON_ITERATIONS = 9
    FIBER_LENGTH = 10  #: m


class Grf(IntEnum):
    """Columns of the per-sphere contact outputs ``work.grf``."""

    NORMAL = 0  #: N
    FRICTION = 1  #: N
    FX = 2  #: N, world frame
    FY = 3  #: N, world frame
    PX = 4  #: m, contact point x
    DEPTH = 5  #: m, penetration (negative: clearance)


MID_SWING_WINDOW_M = 0.1
"""Half-width, m, of the fore-aft window around the other foot in which ``swing_clearance``
reads the swinging foot: where its toe passes lowest (minimum toe clearance; D69)."""

#: per-step quantities a range measure can bound: (name, unit in objective files, SI factor,
#: per leg, meaning). Angles are written in degrees in objective files, radians inside.
QUANTITY_TABLE: tuple[tuple[str, str, float, bool, str], ...] = (
    ("trunk_lean", "deg", 0.017453292519943295, False, "upper-body forward lean (+forward)"),
    ("trunk_lean_velocity", "deg/s", 0.017453292519943295, False, "rate of forward lean"),
    ("hip_flexion", "deg", 0.017453292519943295, True, "hip flexion angle (+flexion)"),
    ("knee_flexion", "deg", 0.017453292519943295, True, "knee flexion angle (+flexion)"),
    ("ankle_angle", "deg", 0.017453292519943295, True, "ankle angle (+dorsiflexion)"),
    ("speed_error", "m/s", 1.0, False, "horizontal COM speed minus the target speed"),
    ("grf_normal", "BW", 1.0, True, "normal ground force on the foot / body weight"),
    ("knee_limit_torque", "N m", 1.0, True, "|passive knee-limit torque|"),
    ("pelvis_acceleration", "m/s2", 1.0, False, "|pelvis acceleration| (over a control step)"),
    ("max_activation", "1", 1.0, False, "largest muscle activation"),
    ("grf_rate", "BW/s", 1.0, True, "|rate of change| of the normal ground force on the foot"),
    ("stride_time", "s", 1.0, True, "the leg's last stride time, heel strike to heel strike "
     "(counted from its second heel strike on)"),
    ("activation_squared", "1", 1.0, False, "mean over the muscles of activation squared"),
    ("stance_knee_flexion", "deg", 0.017453292519943295, True,
     "knee flexion (+flexion) from the leg's heel strike to the other leg's (early and late "
     "stance, not liftoff)"),
    ("swing_clearance", "mm", 0.001, True,
     "lowest clearance of the foot's contact spheres above the ground plane while the leg "
     f"swings past the other foot (swing phases, feet within {MID_SWING_WINDOW_M:g} m fore-aft)"),
)
Quantity = IntEnum("Quantity", [(n.upper(), i) for i, (n, _, _, _, _) in
                                enumerate(QUANTITY_TABLE)])
Quantity.__doc__ = "Index of each range-measure quantity (QUANTITY_TABLE)."
QUANTITY_NAMES: tuple[str, ...] = tuple(q[0] for q in QUANTITY_TABLE)


class Penalty(IntEnum):
    """How a range measure counts a value outside its range."""

    ABSOLUTE = 0  #: |excess|
    SQUARED = 1  #: excess^2
