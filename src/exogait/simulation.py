"""Forward simulation of the coupled human-exoskeleton system: the Python API.

>>> import exogait
>>> model = exogait.load_model()
>>> result = exogait.simulate(model, exogait.load_scenario("flat-1.0"), duration=2.0)
>>> result.summary["stop_reason"], result.timeseries["time_s"].shape  # doctest: +SKIP

:func:`simulate` runs a scenario to its end; :class:`Simulation` steps it under your control
(reset, step, get/set state, sensors, and excitations or cable forces written from Python).
Both run :func:`exogait.core.step.step` on an immutable :data:`~exogait.core.model.SimModel`
and one :data:`~exogait.core.data.SimData`.

Modes (docs/decisions.md D22): ``fast`` (default), semi-implicit Euler at 1 ms with the
interaction and contact linearly implicit; ``paper``, RK4 at 0.5 ms with the interaction as
implicit half steps. Both run the controller, the measures and the record every 5 ms.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from exogait import __version__
from exogait.control import reflex
from exogait.control.exo import call_controller, reset_controller, sensor_values
from exogait.control.phases import PHASE_NAMES
from exogait.core import step as core_step
from exogait.core.data import SimData, get_state, make_data, set_state
from exogait.core.layout import (
    MAX_COM_HEIGHT_M,
    MAX_COM_SPEED_M_S,
    MEASURE_NAMES,
    Com,
    Counter,
    ExoControl,
    MuscleControl,
    Status,
)
from exogait.core.model import DT_CONTROL, MODES, SimModel, compile_model
from exogait.core.record import column_names
from exogait.dynamics.system import (
    IA,
    ILM,
    IQ,
    IV,
    NY,
    forces,
    initial_load_offset,
    make_params,
    make_work,
)
from exogait.errors import ExogaitError
from exogait.io.params import read_params
from exogait.io.summary import finish_summary
from exogait.model.loader import COORDINATES, MUSCLES, SIDES, Model
from exogait.muscle.hill import static_equilibrium_fiber_length
from exogait.scenario import Scenario, resolve_params_path

DT_SIM = DT_CONTROL

STOP_REASONS = {
    Status.DONE: "completed",
    Status.FELL: "fell",
    Status.NONFINITE: "non-finite state",
    Status.SINGULAR: "singular mass matrix",
    Status.STALLED: "fell",
    Status.OUT_OF_BOUNDS: "out of bounds",
}


def state_names() -> list[str]:
    """Names of the entries of the state vector y."""
    return ([f"q[{c}]" for c in COORDINATES] + [f"dq[{c}]" for c in COORDINATES]
            + [f"{s}_{m}_fiber_length" for s in SIDES for m in MUSCLES]
            + [f"{s}_{m}_activation" for s in SIDES for m in MUSCLES])


@dataclass
class SimResult:
    """Outcome of :func:`simulate`: time series (one row per 5 ms) and a summary.

    Attributes
    ----------
    summary : dict
        What ``summary.json`` holds.
    timeseries : dict of str -> ndarray
        Column name -> values (views into ``data``).
    columns, data :
        The same time series as names and a (rows, columns) array.
    objective_sums : dict
        The accumulated measures (core/layout.py MEASURE_TABLE) and the final COM x.
    final_state : ndarray
        The state vector y at the end.
    """

    columns: list[str]
    data: np.ndarray
    summary: dict[str, Any]
    final_state: np.ndarray
    objective_sums: dict[str, float] = field(default_factory=dict)

    @property
    def timeseries(self) -> dict[str, np.ndarray]:
        return {c: self.data[:, i] for i, c in enumerate(self.columns)}

    def column(self, name: str) -> np.ndarray:
        """One column of the time series by name."""
        return self.data[:, self.columns.index(name)]


def load_params(source: str | None, scenario: Scenario) -> tuple[np.ndarray, str]:
    """Reflex parameters as an array, from a path/name or the scenario's default."""
    path = resolve_params_path(source if source is not None else scenario.params_source)
    return reflex.params_to_array(read_params(path)), str(path)


# --------------------------------------------------------------------------------------------
# Initial state
# --------------------------------------------------------------------------------------------
def initial_state_vector(model: Model, scenario: Scenario, params: np.ndarray) -> np.ndarray:
    """The state at t = 0 (docs/decisions.md D16): posture, exo aligned, muscles in equilibrium.

    The height is then set so the contact spheres statically carry ``initial_load`` x body
    weight (as SCONE's initial_load; 1 by default), on a slope against the sloped plane; with
    ``initial_load = 0`` the reference height is kept (on a slope, the lowest sphere keeps its
    flat-ground clearance). On a slope the linear velocity is turned along the slope.
    Activations start at the reflex controller's first excitations (at least a_min; without the
    scenario's motor noise), with fibre lengths in static equilibrium. The posture's offsets in
    ``params`` (``offset_*``, D71; zero but in the flat-0.9, flat-1.1 and uphill-1.0 sets) are added
    to the reference angles first.
    """
    v0 = scenario.initial_state["values"]
    d0 = scenario.initial_state["velocities"]
    w = reflex.complete_params(params)
    y = np.zeros(NY)
    for i, name in enumerate(COORDINATES):
        ref = INITIAL_COORDINATE[name]
        y[IQ + i] = v0[ref]
        y[IV + i] = d0[ref]
        offset = INITIAL_OFFSET.get(name)
        if offset is not None:
            y[IQ + i] += w[reflex.PARAM_NAMES.index(offset)]
    P = make_params(model)
    W = make_work(model)
    y[ILM:IA] = model.l_opt
    y[IA:] = model.a_min
    zero2 = np.zeros(2)
    if scenario.initial_load > 0.0:
        _set_initial_load(P, W, y, scenario.slope, scenario.initial_load * model.total_mass
                          * model.gravity, float(model.contact[0]))
    elif scenario.slope != 0.0:
        clear_flat = _min_clearance(P, W, y, 0.0)
        clear = _min_clearance(P, W, y, scenario.slope)
        y[IQ + 1] += (clear_flat - clear) / math.cos(scenario.slope)
    if scenario.slope != 0.0:
        vx, vy = y[IV + 0], y[IV + 1]
        c, s = math.cos(scenario.slope), math.sin(scenario.slope)
        y[IV + 0], y[IV + 1] = c * vx - s * vy, s * vx + c * vy
    # noise-free: the noise of control step 0 belongs to the run, not to its initial state
    quiet = dataclasses.replace(scenario, noise=(0.0, 0.0, 0))
    m = compile_model(model, quiet, "fast", exo_control="transparent", phys=P)
    for _ in range(2):  # equilibrate fibres, then take the controller's first excitations
        forces(P, W, y, zero2, scenario.slope)
        for k in range(model.f_opt.shape[0]):
            y[ILM + k] = static_equilibrium_fiber_length(
                y[IA + k], W.lmt[k], model.l_opt[k], model.l_slack[k], model.alpha_opt[k],
                model.table_afl, model.table_pfl, model.table_tfl)
        d = make_data(model, m, params)
        d.y[:] = y
        core_step.step1(m, d)
        y[IA:] = np.clip(d.excitation, model.a_min, 1.0)
    return y


#: the initial-state (reference model) coordinate each model coordinate starts at; the
#: exoskeleton thighs start aligned with the human thighs
INITIAL_COORDINATE = {
    "x_UB": "pelvis_tx", "y_UB": "pelvis_ty", "q_UB": "pelvis_tilt",
    "r_hip": "hip_flexion_r", "r_knee": "knee_angle_r", "r_ankle": "ankle_angle_r",
    "r_exo": "hip_flexion_r",
    "l_hip": "hip_flexion_l", "l_knee": "knee_angle_l", "l_ankle": "ankle_angle_l",
    "l_exo": "hip_flexion_l",
}
#: the offset parameter (D71) added to each model coordinate's initial value: the exoskeleton
#: thighs take their hip's, so they start aligned; the pelvis translations have none (SCONE
#: excludes them too: the height is set by the initial load)
INITIAL_OFFSET: dict[str, str] = dict(
    zip(reflex.INITIAL_OFFSET_COORDINATES, reflex.INITIAL_OFFSET_NAMES, strict=True))
INITIAL_OFFSET.update(r_exo=INITIAL_OFFSET["r_hip"], l_exo=INITIAL_OFFSET["l_hip"])


def _set_initial_load(P, W, y, slope, load, k) -> None:
    """Shift y_UB so the spheres' static (elastic) normal forces add up to ``load`` N.

    As SCONE's ``initial_load``: the reference state's height is not on the ground exactly.
    Bisection on the height offset in one compiled call (initial_load_offset).
    """
    y[IQ + 1] += initial_load_offset(P, W, y, slope, load, k, np.zeros_like(y), np.zeros(2))


def _min_clearance(P, W, y, slope) -> float:
    forces(P, W, y, np.zeros(2), slope)
    return float(np.min(-W.grf[:, 5]))


# --------------------------------------------------------------------------------------------
# Simulation: step-by-step control
# --------------------------------------------------------------------------------------------
class Simulation:
    """A simulation you step yourself, as MuJoCo's model + data.

    Parameters
    ----------
    model : Model
    scenario : Scenario
    params : ndarray or mapping, optional
        Reflex parameters (all of ``PARAM_NAMES``, a shorter vector of one of the lengths
        ``reflex.COMPLETABLE_LENGTHS``, or name -> value); the scenario's set when omitted.
    mode : {"fast", "paper"}
    muscle_control : {"reflex", "external"}
        ``external``: write ``excitation`` yourself before each :meth:`step`.
    exo_control : {"transparent", "profile", "external"}, optional
        Default: the scenario's controller (a Python controller class runs as ``external``,
        called each control step). ``external`` with no controller: write ``cable_force``.
    record : int
        Rows of the time-series buffer (0: no recording).
    substeps : int, optional
        Integrator substeps per 5 ms control step instead of the mode's (accuracy studies).
    range_measures : sequence of RangeMeasure, optional
        Per-step range terms of an objective to accumulate (exogait.optimize.objectives).

    Examples
    --------
    >>> sim = Simulation(load_model(), load_scenario("flat-1.0"))  # doctest: +SKIP
    >>> sim.step(200); state = sim.get_state(); sim.step(100)      # doctest: +SKIP
    >>> sim.set_state(state); sim.step(100)  # continues bit for bit # doctest: +SKIP
    """

    def __init__(self, model: Model, scenario: Scenario,
                 params: np.ndarray | Mapping[str, float] | None = None, *, mode: str = "fast",
                 muscle_control: str = "reflex", exo_control: str | None = None,
                 record: int = 0, substeps: int | None = None, range_measures: tuple = ()):
        if params is None:
            params, _ = load_params(None, scenario)
        elif isinstance(params, Mapping):
            params = reflex.params_to_array(params)
        self.params = np.array(params, dtype=np.float64)
        try:
            self.params = reflex.complete_params(self.params)  # a vector of the older tables
        except ValueError as e:
            raise ExogaitError(f"params: {e}") from None
        self.model_data = model
        self.scenario = scenario
        self.mode = mode
        self.controller = scenario.exo.python if exo_control is None else None
        self.model: SimModel = compile_model(model, scenario, mode,
                                             muscle_control=muscle_control,
                                             exo_control=exo_control, substeps=substeps,
                                             range_measures=tuple(range_measures))
        self.columns = column_names(model)
        self.data: SimData = make_data(model, self.model, self.params, n_rows=record,
                                       n_columns=len(self.columns) if record else 0)
        self.status = Status.RUNNING
        self.reset()

    # state ----------------------------------------------------------------------------------
    def reset(self, state: np.ndarray | None = None) -> None:
        """Back to t = 0: the scenario's initial state (or ``state``, a state vector y)."""
        d = self.data
        for name in d._fields:
            v = getattr(d, name)
            if isinstance(v, np.ndarray) and name not in ("reflex_params", "y"):
                v[...] = 0
        set_state_work_zero(d)
        d.last_strike[:] = -1.0
        d.y[:] = (initial_state_vector(self.model_data, self.scenario, self.params)
                  if state is None else state)
        self.status = Status.RUNNING
        if self.controller is not None:
            reset_controller(self.controller, self.scenario.exo.name)

    def get_state(self) -> dict[str, np.ndarray]:
        """A copy of everything that determines the future (all data fields but the record)."""
        return get_state(self.data)

    def set_state(self, state: Mapping[str, np.ndarray]) -> None:
        """Restore a :meth:`get_state` copy; the run then continues bit for bit."""
        set_state(self.data, dict(state))
        code = Status(int(self.data.counters[Counter.STATUS]))
        self.status = Status.RUNNING if code in (Status.RUNNING, Status.DONE) else code

    # stepping -------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time, s."""
        return int(self.data.counters[Counter.STEP]) * DT_SIM

    @property
    def done(self) -> bool:
        """True once the run stopped (fell, stalled or failed)."""
        return self.status not in (Status.RUNNING, Status.DONE)

    def step(self, n: int = 1) -> Status:
        """Advance ``n`` control steps (5 ms each); returns the :class:`Status`."""
        if self.done:
            return self.status
        m, d = self.model, self.data
        if self.controller is None:
            status = Status(core_step.step(m, d, int(n)))
        else:
            status = Status.DONE
            for _ in range(int(n)):
                status = Status(core_step.step1(m, d))
                if status != Status.RUNNING:
                    break
                cmd = call_controller(self.controller, self.scenario.exo.name, self.time,
                                      self.sensors, n_actuators=d.actuator_torque.shape[0])
                d.controls[:cmd.shape[0]] = cmd
                status = Status(core_step.step2(m, d))
                if status != Status.RUNNING:
                    break
            if status == Status.RUNNING:
                status = Status.DONE
        self.status = status
        return status

    # named access ---------------------------------------------------------------------------
    @property
    def sensors(self) -> dict[str, float]:
        """The sensors of the current control step, by name (control/exo.py SENSOR_TABLE)."""
        return sensor_values(self.model, self.data, self.time)

    @property
    def excitation(self) -> np.ndarray:
        """Muscle excitations, writable with ``muscle_control="external"`` (MUSCLE order)."""
        return self.data.excitation

    @excitation.setter
    def excitation(self, value) -> None:
        if self.model.muscle_control != MuscleControl.EXTERNAL:
            raise ExogaitError("excitation is set by the reflex controller; create the "
                               "Simulation with muscle_control='external' to write it")
        self.data.excitation[:] = np.clip(np.asarray(value, dtype=np.float64), 0.0, 1.0)

    @property
    def cable_force(self) -> np.ndarray:
        """Commanded cable forces (N, right and left), writable with exo_control='external'."""
        return self.data.cable_force

    @cable_force.setter
    def cable_force(self, value) -> None:
        self._write_device("cable_force", value)

    @property
    def actuator_torque(self) -> np.ndarray:
        """Torque-actuator commands (N m, model ``actuator_names`` order), writable with
        exo_control='external'."""
        return self.data.actuator_torque

    @actuator_torque.setter
    def actuator_torque(self, value) -> None:
        self._write_device("actuator_torque", value)

    def _write_device(self, field: str, value) -> None:
        """Write a device command; only when the exoskeleton stage is external."""
        if self.model.exo_control != ExoControl.EXTERNAL or self.controller is not None:
            raise ExogaitError(f"{field} is set by the scenario's exoskeleton controller; "
                               f"create the Simulation with exo_control='external' to write it")
        getattr(self.data, field)[:] = np.asarray(value, dtype=np.float64)

    @property
    def outputs(self) -> dict[str, float]:
        """Outputs of the last control step by column name (a row of the time series)."""
        row = np.zeros(len(self.columns))
        d = self.data
        core_step.record_row(self.model, d, self.time, row)
        return dict(zip(self.columns, row.tolist(), strict=True))

    def recorded(self) -> np.ndarray:
        """A copy of the time-series rows recorded so far, (rows, :attr:`columns`); no rows
        when the simulation was made with ``record=0``."""
        return self.data.rec[:int(self.data.counters[Counter.ROW])].copy()

    @property
    def timeseries(self) -> dict[str, np.ndarray]:
        """The rows recorded so far by column name (copies), as :class:`SimResult` has them."""
        rows = self.recorded()
        return {c: rows[:, i] for i, c in enumerate(self.columns)}

    @property
    def measures(self) -> dict[str, float]:
        """The accumulated measures by name (core/layout.py MEASURE_TABLE)."""
        return {name: float(self.data.measures[i]) for i, name in enumerate(MEASURE_NAMES)}

    def com_x(self) -> float:
        """COM x (m) of the current state, evaluated afresh."""
        m, d = self.model, self.data
        forces(m.phys, d.work, d.y, d.controls, m.slope)
        core_step.com_state(m.phys, d.work, m.slope, d.com)
        return float(d.com[Com.X])


def set_state_work_zero(d: SimData) -> None:
    """Zero the scratch tuple (the Newton warm starts among it)."""
    for sub in d.work:
        sub[...] = 0


# --------------------------------------------------------------------------------------------
# simulate: a whole run
# --------------------------------------------------------------------------------------------
def simulate(model: Model, scenario: Scenario, params: np.ndarray | None = None, *,
             duration: float | None = None, mode: str = "fast", record: bool = True,
             progress: Callable[[float, float], None] | None = None,
             params_source: str | None = None, substeps: int | None = None,
             range_measures: tuple = ()) -> SimResult:
    """Simulate a scenario to its end (or a fall).

    Parameters
    ----------
    model : Model
        From :func:`exogait.load_model`.
    scenario : Scenario
        From :func:`exogait.load_scenario`.
    params : ndarray, optional
        The reflex parameters (``exogait.control.reflex.PARAM_NAMES`` order; a shorter vector
        of one of the lengths ``COMPLETABLE_LENGTHS`` is extended with the later tables'
        initial values); the scenario's parameter set when omitted.
    duration : float, optional
        Simulated time, s (default: the scenario's).
    mode : {"fast", "paper"}
    record : bool
        Keep the time series (False: only the summary, as an optimiser needs).
    progress : callable(t, duration), optional
        Called every 0.25 s of simulated time.
    substeps : int, optional
        Integrator substeps per control step instead of the mode's.

    Returns
    -------
    SimResult
    """
    if params is None:
        params, params_source = load_params(None, scenario)
    dur = scenario.duration if duration is None else float(duration)
    if not math.isfinite(dur) or dur <= 0:
        raise ExogaitError(f"duration must be a positive number of seconds, got {duration!r}")
    n_total = int(round(dur / DT_SIM))
    sim = Simulation(model, scenario, params, mode=mode, record=n_total + 1 if record else 0,
                     substeps=substeps, range_measures=range_measures)
    t0 = time.perf_counter()
    # chunks of 0.25 s for the progress callback; without one, the whole run in one call
    chunk = max(1, int(round(0.25 / DT_SIM))) if progress is not None else max(1, n_total)
    status = Status.DONE
    d = sim.data
    while int(d.counters[Counter.STEP]) < n_total:
        status = sim.step(min(chunk, n_total - int(d.counters[Counter.STEP])))
        if progress is not None:
            progress(sim.time, dur)
        if status != Status.DONE:
            break
    wall = time.perf_counter() - t0
    return _result(sim, status, wall, params_source, record)


def simulate_population(model: Model, scenario: Scenario, params: list[np.ndarray], *,
                        duration: float | None = None, mode: str = "fast",
                        threads: int | None = None, range_measures: tuple = ()) -> list[SimResult]:
    """Simulate many reflex-parameter candidates of one scenario (no recording).

    The candidates share one compiled model; each thread advances a contiguous chunk of them
    in one compiled, GIL-free call (:func:`exogait.core.step.step_population`), so a
    population uses the cores of one process without pickling. Results are bitwise those of
    :func:`simulate` with ``record=False``, whatever ``threads`` is.

    Parameters
    ----------
    params : list of ndarray
        One parameter vector per candidate (as for :func:`simulate`).
    threads : int, optional
        Threads (default: ``os.cpu_count()``, at most one per candidate).
    """
    import os
    from concurrent.futures import ThreadPoolExecutor

    from numba.typed import List

    dur = scenario.duration if duration is None else float(duration)
    if not math.isfinite(dur) or dur <= 0:
        raise ExogaitError(f"duration must be a positive number of seconds, got {duration!r}")
    n_total = int(round(dur / DT_SIM))
    if not params:
        return []
    sims = [Simulation(model, scenario, w, mode=mode, range_measures=range_measures)
            for w in params]
    if sims[0].controller is not None:  # Python controllers step in Python, one at a time
        out = []
        for sim in sims:
            t0 = time.perf_counter()
            status = sim.step(n_total)
            out.append(_result(sim, status, time.perf_counter() - t0, None, False))
        return out
    n_threads = max(1, min(len(sims), threads or os.cpu_count() or 1))
    bounds = np.linspace(0, len(sims), n_threads + 1).round().astype(int)
    status = np.zeros(len(sims), dtype=np.int64)
    m = sims[0].model

    def run_chunk(k: int) -> float:
        lo, hi = bounds[k], bounds[k + 1]
        t0 = time.perf_counter()
        if hi > lo:
            core_step.step_population(m, List([s.data for s in sims[lo:hi]]), n_total,
                                      status[lo:hi])
        return (time.perf_counter() - t0) / max(hi - lo, 1)

    with ThreadPoolExecutor(n_threads) as pool:
        walls = list(pool.map(run_chunk, range(n_threads)))
    out = []
    for i, sim in enumerate(sims):
        st = Status(int(status[i]))
        sim.status = st
        k = int(np.searchsorted(bounds, i, side="right")) - 1
        out.append(_result(sim, st, walls[k], None, False))
    return out


def _result(sim: Simulation, status: Status, wall: float, params_source: str | None,
            record: bool) -> SimResult:
    model, scenario, d = sim.model_data, sim.scenario, sim.data
    columns = sim.columns
    data = sim.recorded() if record else np.zeros((0, len(columns)))
    t_end = sim.time
    reason = STOP_REASONS[status]
    if status == Status.NONFINITE:
        reason += f" ({state_names()[int(d.counters[Counter.BAD_INDEX])]} at t = {t_end:.3f} s)"
    elif status == Status.FELL:
        reason += f" (centre of mass below {scenario.fall_fraction:g} of its initial height)"
    elif status == Status.OUT_OF_BOUNDS:
        reason += (f" (centre of mass above {MAX_COM_HEIGHT_M:g} m or faster than "
                   f"{MAX_COM_SPEED_M_S:g} m/s at t = {t_end:.3f} s: check the model and "
                   f"initial state)")
    elif status == Status.STALLED:
        reason += (f" (gait stalled: a leg made no heel strike for "
                   f"{scenario.max_step_interval:g} s)")
    x_end = sim.com_x()
    sums = sim.measures
    sums["steps"] = int(sums["steps"])
    del sums["com_height_start_m"]
    sums["x_com_end_m"] = x_end
    if d.range_sums.shape[0]:
        sums["range_means"] = (d.range_sums / np.maximum(d.range_steps, 1.0)).tolist()
    dist = x_end - sums["x_com_start_m"]
    mass = model.total_mass
    e_met = sums["metabolic_energy_J"]
    summary = {
        "scenario": scenario.name,
        "scenario_file": scenario.source,
        "mode": sim.mode,
        "simulated_time_s": round(t_end, 6),
        "fell": status in (Status.FELL, Status.STALLED),
        "stop_reason": reason,
        "distance_m": dist,
        "mean_speed_m_s": dist / t_end if t_end > 0 else 0.0,
        "metabolic_energy_J": e_met,
        "cost_of_transport_J_per_kg_m": e_met / (mass * dist) if dist > 0 else None,
        "cost_of_transport_human_J_per_kg_m":
            e_met / (model.human_mass * dist) if dist > 0 else None,
        "wall_time_s": wall,
        "target_speed_m_s": scenario.target_speed,
        "slope_rad": scenario.slope,
        "total_mass_kg": mass,
        "human_mass_kg": model.human_mass,
        "params": dict(zip(reflex.PARAM_NAMES, sim.params.tolist(), strict=True)),
        "params_source": params_source,
        "model_file": model.source,
        "model_sha256": model.sha256,
        "initial_state": scenario.initial_state_name,
        "exoskeleton_controller": scenario.exo.name,
        "exoskeleton_options": scenario.exo.options,
        "neural_delays_s": list(scenario.delays),
        "exogait_version": __version__,
        "versions": _versions(),
        "phase_names": list(PHASE_NAMES),
    }
    summary = finish_summary(summary, model)  # CoT per kg of the human, failed flag, no NaN
    return SimResult(columns, data, summary, d.y.copy(), sums)


def _versions() -> dict[str, str]:
    import platform

    import numba

    return {"exogait": __version__, "python": platform.python_version(),
            "numpy": np.__version__, "numba": numba.__version__}


__all__ = ["simulate", "simulate_population", "Simulation", "SimResult", "column_names",
           "initial_state_vector", "load_params", "state_names", "DT_SIM", "MODES"]
