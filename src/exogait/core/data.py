"""The mutable simulation data: all state and scratch of one run, with named fields.

As MuJoCo's ``mjData``: one structure per simulation, advanced in place by
:func:`exogait.core.step.step`. Its fields are generated from :data:`DATA_FIELDS`; ``qpos``,
``qvel``, ``fiber_length`` and ``activation`` are views into the state vector ``y``.
:func:`get_state` / :func:`set_state` copy every field but the recording buffer, so a restored
run continues bit for bit.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from exogait.control import reflex
from exogait.core.layout import Com, Counter, Heat, Measure
from exogait.core.model import SimModel
from exogait.dynamics.system import IA, ILM, IQ, IV, NY, Work, make_work
from exogait.model.loader import Model

#: (field, unit, meaning); ``state`` fields are what :func:`get_state` saves (all but ``rec``)
DATA_FIELDS: tuple[tuple[str, str, str], ...] = (
    ("y", "-", "state vector: q, dq, fibre lengths, activations (exogait.dynamics.system)"),
    ("qpos", "rad, m", "view of y: generalised coordinates"),
    ("qvel", "rad/s, m/s", "view of y: generalised velocities"),
    ("fiber_length", "m", "view of y: fibre lengths"),
    ("activation", "1", "view of y: activations"),
    ("reflex_params", "-", "the reflex parameters (control/reflex.py PARAM_NAMES)"),
    ("phases", "-", "int64[n_legs]: gait phase of each leg (control/phases.py)"),
    ("phases_before", "-", "int64[n_legs]: gait phase at the previous control step"),
    ("sensors", "-", "the reflex sensor vector (control/reflex.py SENSOR_NAMES)"),
    ("hist", "-", "ring buffer of sensor vectors, one row per control step"),
    ("excitation", "1", "muscle excitations (written from Python in external mode)"),
    ("controls", "N, N m", "device commands: cable forces per leg, actuator torques, pelvis force"),
    ("cable_force", "N", "view of controls: cable force per leg (written in external mode)"),
    ("actuator_torque", "N m", "view of controls: torque actuators (written in external mode)"),
    ("pelvis_force", "N", "view of controls: perturbation force on the pelvis, world x, y"),
    ("controls_applied", "N, N m", "device commands as applied at the last control step"),
    ("activation_hist", "1", "ring buffer of the muscle-proportional controller's activations"),
    ("leg_load", "BW", "|ground force on the foot| / body weight, per leg"),
    ("foot_offset", "m", "foot COM x minus hip x, per leg"),
    ("last_strike", "s", "time of each leg's last heel strike (-1: none yet)"),
    ("stride_time", "s", "each leg's last measured stride time (0: none yet)"),
    ("com", "m, m/s", "centre of mass (core/layout.py Com)"),
    ("metabolic_rate", "W", "per-muscle metabolic rate at the control step"),
    ("metabolic_parts", "W", "per-muscle parts of that rate (core/layout.py Heat)"),
    ("measures", "-", "accumulated measures (core/layout.py MEASURE_TABLE)"),
    ("range_sums", "-", "accumulated penalties of the range measures (model.range_*)"),
    ("range_steps", "1", "control steps each range measure has counted"),
    ("pelvis_velocity_before", "m/s", "pelvis velocity at the previous control step"),
    ("grf_normal_before", "BW", "normal ground force per foot at the previous control step"),
    ("counters", "-", "int64 bookkeeping (core/layout.py Counter)"),
    ("work", "-", "scratch of the force evaluation (exogait.dynamics.system.Work)"),
    ("ytmp", "-", "RK4 scratch"),
    ("k1", "-", "RK4 scratch"),
    ("k2", "-", "RK4 scratch"),
    ("k3", "-", "RK4 scratch"),
    ("k4", "-", "RK4 scratch"),
    ("rec", "-", "recording buffer, one row per control step (0 rows: no recording)"),
)
SimData = namedtuple("SimData", [f for f, _, _ in DATA_FIELDS])
SimData.__doc__ = "Mutable simulation data (fields: DATA_FIELDS)."

_VIEWS = ("qpos", "qvel", "fiber_length", "activation", "cable_force", "actuator_torque",
          "pelvis_force")


def make_data(model: Model, m: SimModel, reflex_params: np.ndarray, n_rows: int = 0,
              n_columns: int = 0) -> SimData:
    """Allocate the data of one simulation (zero state; see ``Simulation.reset``).

    Parameters
    ----------
    model : Model
        Sizes the scratch buffers.
    m : SimModel
        Sizes the sensor ring buffer.
    reflex_params : ndarray
        The reflex parameters (copied; a shorter vector of one of the lengths
        ``COMPLETABLE_LENGTHS`` is completed with the later tables' initial values,
        :func:`exogait.control.reflex.complete_params`).
    n_rows, n_columns : int
        Size of the recording buffer (0 rows: record nothing).
    """
    n_legs = m.muscle_index.shape[0]
    n_mus = m.phys.f_opt.shape[0]
    y = np.zeros(NY)
    n_act = m.phys.act_coord.shape[0]
    controls = np.zeros(n_legs + n_act + 2)
    return SimData(
        y=y, qpos=y[IQ:IV], qvel=y[IV:ILM], fiber_length=y[ILM:IA], activation=y[IA:],
        # the kernel reads every entry without bounds checks: always the full vector
        reflex_params=np.ascontiguousarray(reflex.complete_params(reflex_params)),
        phases=np.zeros(n_legs, dtype=np.int64),
        phases_before=np.zeros(n_legs, dtype=np.int64),
        sensors=np.zeros(reflex.N_SENSORS),
        hist=np.zeros((m.hist_rows, reflex.N_SENSORS)),
        excitation=np.zeros(n_mus), controls=controls, cable_force=controls[:n_legs],
        actuator_torque=controls[n_legs:n_legs + n_act], pelvis_force=controls[n_legs + n_act:],
        controls_applied=np.zeros(controls.shape[0]),
        activation_hist=np.zeros((m.exo_delay_steps + 1, n_legs)),
        leg_load=np.zeros(n_legs), foot_offset=np.zeros(n_legs),
        last_strike=np.full(n_legs, -1.0), stride_time=np.zeros(n_legs),
        com=np.zeros(len(Com)), metabolic_rate=np.zeros(n_mus),
        metabolic_parts=np.zeros((n_mus, len(Heat))),
        measures=np.zeros(len(Measure)), counters=np.zeros(len(Counter), dtype=np.int64),
        range_sums=np.zeros(m.range_quantity.shape[0]),
        range_steps=np.zeros(m.range_quantity.shape[0]),
        pelvis_velocity_before=np.zeros(2), grf_normal_before=np.zeros(n_legs),
        work=make_work(model), ytmp=np.zeros(NY), k1=np.zeros(NY), k2=np.zeros(NY),
        k3=np.zeros(NY), k4=np.zeros(NY),
        rec=np.zeros((n_rows, n_columns)),
    )


def _arrays(d: SimData) -> dict[str, np.ndarray]:
    out = {}
    for name in SimData._fields:
        if name in _VIEWS or name == "rec":
            continue
        v = getattr(d, name)
        if isinstance(v, tuple):  # the nested scratch tuple
            for sub in v._fields:
                out[f"{name}.{sub}"] = getattr(v, sub)
        else:
            out[name] = v
    return out


def get_state(d: SimData) -> dict[str, np.ndarray]:
    """A copy of every field of ``d`` but the recording buffer (``work.*`` for the scratch)."""
    return {k: v.copy() for k, v in _arrays(d).items()}


def set_state(d: SimData, state: dict[str, np.ndarray]) -> None:
    """Restore a :func:`get_state` copy into ``d`` in place (shapes must match)."""
    dst = _arrays(d)
    missing = sorted(set(dst) - set(state))
    extra = sorted(set(state) - set(dst))
    if missing or extra:
        raise ValueError(f"state does not match this simulation (missing {missing}, "
                         f"unknown {extra})")
    for k, v in dst.items():
        src = np.asarray(state[k])
        if src.shape != v.shape:
            raise ValueError(f"state[{k!r}]: shape {src.shape}, expected {v.shape}")
        v[...] = src


__all__ = ["SimData", "DATA_FIELDS", "Work", "make_data", "get_state", "set_state"]
