"""The search space: physiological bounds and the normalisation CMA-ES works in.

CMA-ES searches x with w_i = w0_i + s_i * x_i over the parameters the scenario's controller
variant reads (:func:`active_indices`: the paper's 29; the ``gh2010_placement`` variant's 29;
38 for ``gh2010_plus_placement`` and ``gh2010_load_balance``; those and their own 2 for
``gh2010_pushoff`` and for ``gh2010_sol_length``; the 38 and its own 4 for
``gh2010_speed_trigger``; the 38 and its own 1 for ``gh2010_vasti_late``; the 38 and its own
2 for ``gh2010_speed_lean``; the 38 and those 1 and 2 for ``gh2010_speed_lean_vasti``; and,
when the scenario sets ``search_initial_offsets``, the 7 offsets of the initial posture (D71;
the rest keep their values w0), where w0 are the initial parameters and s_i = max(|w0_i|, 0.05)
(0.5 rad for the offsets):
a step of sigma = 0.01 (the paper's) is a 1 % change of each nonzero parameter, and of 0.0005 for a
parameter that starts at zero (as the push-off constants do). Bounds: ``PARAM_BOUNDS``, from the
parameter table in control/reflex.py (the ranges of SCONE's Geyer-Herr controller, with the
paper's sign convention: the equations carry the signs, so gains are >= 0; the later
variants' own ranges in their tables):

* gains K_*: [0, 10] (the speed trigger's signed K_*_TR: [-10, 10], D67); reference lengths
  l0_*: [0, 2] (l_M / l_opt);
* constant stimulations C*: [-1, 1] (a negative constant inhibits: {.}_+ clips the sum);
* q_knee_threshold: [0, 1] rad of knee flexion; q0_UB: [-1, 1] rad (pelvis_tilt convention).
"""

from __future__ import annotations

import numpy as np

from exogait.control.reflex import (
    INITIAL_OFFSET_NAMES,
    PARAM_BOUNDS,
    PARAM_NAMES,
    variant_param_names,
)

SCALE_FLOOR = 0.05
#: the initial posture's offsets (D71) start at zero; their floor is their bound, so that a step
#: sigma = 0.015 moves an angle by about 0.0075 rad, of the order of SCONE's 0.01 rad
OFFSET_SCALE_FLOOR = 0.5
SCALE_FLOORS = np.array([OFFSET_SCALE_FLOOR if n in INITIAL_OFFSET_NAMES else SCALE_FLOOR
                         for n in PARAM_NAMES])
"""The floor of each parameter's scale s_i (PARAM_NAMES order)."""


def active_indices(variant: str, initial_offsets: bool = False) -> np.ndarray:
    """Indices into ``w`` (PARAM_NAMES order) of the parameters a controller variant reads,
    and with ``initial_offsets`` the initial posture's offsets (D71)."""
    names = set(variant_param_names(variant))
    if initial_offsets:
        names |= set(INITIAL_OFFSET_NAMES)
    return np.array([i for i, n in enumerate(PARAM_NAMES) if n in names], dtype=np.int64)


def bounds() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of every parameter (PARAM_NAMES order), from the one table."""
    lo = np.array([PARAM_BOUNDS[n][0] for n in PARAM_NAMES])
    hi = np.array([PARAM_BOUNDS[n][1] for n in PARAM_NAMES])
    return lo, hi


def scales(w0: np.ndarray) -> np.ndarray:
    """Normalisation scales s_i = max(|w0_i|, floor_i): 0.05, the offsets' 0.5 rad."""
    return np.maximum(np.abs(w0), SCALE_FLOORS)


def to_params(x: np.ndarray, w0: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
    """Parameters w from a normalised point x over the ``active`` indices (default: all)."""
    x = np.asarray(x, dtype=np.float64)
    if active is None:
        return w0 + scales(w0) * x
    w = np.array(w0, dtype=np.float64)
    w[active] += scales(w0)[active] * x
    return w


def normalised_bounds(w0: np.ndarray, active: np.ndarray | None = None
                      ) -> tuple[list[float], list[float]]:
    """Bounds on x (over the ``active`` indices, default all) for cma's ``bounds`` option."""
    lo, hi = bounds()
    s = scales(w0)
    if active is not None:
        lo, hi, s, w0 = lo[active], hi[active], s[active], np.asarray(w0)[active]
    return list((lo - w0) / s), list((hi - w0) / s)
