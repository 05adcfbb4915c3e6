"""Replay an exogait run in OpenSim: the full forward dynamics as an independent reference.

The exported model (:mod:`exogait.interop.opensim_model`) starts from exogait's exact state
(coordinates, speeds, fibre lengths and activations) and is driven by exogait's excitations,
each held over its 5 ms control step (a ``PiecewiseConstantFunction`` per muscle in a
``PrescribedController``: its value at t is that of the last point at or before t, exogait's
hold). Cables get exogait's commanded forces the same way.

Activation floor. exogait raises the excitation to a_min before the activation dynamics
(``muscle/activation.py``), so its activation never falls below a_min. OpenSim's Millard muscle
takes the excitation as given, and an excitation below a_min lets its activation state decay
below a_min while the force uses the clamped value; the state then lags when the excitation
rises again. The replay therefore feeds max(u, a_min), exogait's effective input, by default
(``floor_excitations=False`` shows the difference: docs/performance.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from exogait.dynamics.system import IA, ILM, IV
from exogait.interop.opensim_model import COORDINATE_NAMES, import_opensim
from exogait.model.loader import MUSCLES, SIDES, Model


def record_run(model: Model, scenario: Any, mode: str = "fast", substeps: int | None = None,
               duration: float = 0.2) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, int]:
    """An exogait run as :func:`replay` takes it.

    Returns the state at each control step (n + 1 rows), the excitations and cable forces held
    over each step (n rows), the control step (s) and the integrator substeps per step.
    """
    from exogait.simulation import Simulation

    sim = Simulation(model, scenario, mode=mode, substeps=substeps)
    n = int(round(duration / sim.model.dt_control))
    ys, us, cs = [sim.data.y.copy()], [], []
    for _ in range(n):
        sim.step(1)
        us.append(sim.data.excitation.copy())
        cs.append(sim.data.cable_force.copy())
        ys.append(sim.data.y.copy())
    return np.array(ys), np.array(us), np.array(cs), sim.model.dt_control, sim.model.n_substeps


def _state_index(osim: Any, model: Any, state: Any, coord: Any, kind: str) -> int:
    """Index of a coordinate in OpenSim's Q ('q') or U ('u') vector, found by probing."""
    nq, nu = state.getNQ(), state.getNU()
    state.setQ(osim.Vector(nq, 0.0))
    state.setU(osim.Vector(nu, 0.0))
    if kind == "q":
        coord.setValue(state, 0.5, False)
        v = state.getQ().to_numpy()
    else:
        coord.setSpeedValue(state, 0.5)
        v = state.getU().to_numpy()
    (nz,) = np.nonzero(v)
    if len(nz) != 1:
        raise RuntimeError(f"cannot locate coordinate {coord.getName()} in OpenSim's {kind}")
    return int(nz[0])


def muscle_names(model: Model) -> list[str]:
    """The OpenSim muscle names of the exported model, in exogait's muscle order."""
    return [f"{model.reference_names[k]}_{s}" for s in SIDES for k in range(len(MUSCLES))]


class StateMap:
    """Where exogait's state vector lives in an exported model's OpenSim state.

    ``qi``/``ui``: OpenSim's Q and U indices of exogait's coordinates; ``muscles``: the
    Millard muscles in exogait's order. :meth:`write` sets an OpenSim state from exogait's
    state vector (coordinates, speeds, fibre lengths, activations).
    """

    def __init__(self, osim: Any, om: Any, state: Any, model: Model):
        self.osim = osim
        cs = om.getCoordinateSet()
        coords = [cs.get(COORDINATE_NAMES[j]) for j in range(len(COORDINATE_NAMES))]
        self.n_dof = len(coords)
        self.qi = [_state_index(osim, om, state, c, "q") for c in coords]
        self.ui = [_state_index(osim, om, state, c, "u") for c in coords]
        self.muscles = [osim.Millard2012EquilibriumMuscle.safeDownCast(om.getMuscles().get(n))
                        for n in muscle_names(model)]

    def write(self, state: Any, y: np.ndarray) -> None:
        """Set ``state``'s Q, U, fibre lengths and activations from exogait's ``y``."""
        n = self.n_dof
        qv = np.zeros(state.getNQ())
        uv = np.zeros(state.getNU())
        qv[self.qi] = y[:n]
        uv[self.ui] = y[IV:IV + n]
        state.setQ(self.osim.Vector(qv.tolist()))
        state.setU(self.osim.Vector(uv.tolist()))
        for m, mus in enumerate(self.muscles):
            mus.setActivation(state, float(y[IA + m]))
            mus.setFiberLength(state, float(y[ILM + m]))


def replay(osim_path: str | Path, model: Model, y0: np.ndarray, excitations: np.ndarray,
           dt_control: float, cable_forces: np.ndarray | None = None, *,
           integrator: str = "RungeKuttaMerson", accuracy: float = 1e-8,
           floor_excitations: bool = True) -> np.ndarray:
    """Integrate the exported model from y0 under held excitations; states per control step.

    Parameters
    ----------
    osim_path : path
        The exported model (``exogait export-model``).
    model : Model
        The exogait model it was exported from (muscle order, a_min).
    y0 : float64[NY]
        exogait's initial state vector.
    excitations : float64[n_steps, n_muscles]
        Row k is held over [k dt, (k + 1) dt), exogait's muscle order.
    dt_control : float
        The hold interval, s.
    cable_forces : float64[n_steps, n_legs], optional
        Commanded cable tensions, N (default zero).
    integrator : str
        ``opensim.Manager.IntegratorMethod_<integrator>``.
    accuracy : float
        The integrator's accuracy setting.
    floor_excitations : bool
        Feed max(u, a_min) (exogait's effective excitation; see the module docstring).

    Returns
    -------
    float64[n_steps + 1, 4 * n_coordinates]
        Per control time k dt: q, q' (exogait's coordinate order), fibre lengths and
        activations (exogait's muscle order), as exogait's state vector.
    """
    osim = import_opensim()
    om = osim.Model(str(osim_path))
    n_steps, n_mus = excitations.shape
    names = muscle_names(model)
    u = np.maximum(excitations, model.a_min) if floor_excitations else excitations
    times = np.arange(n_steps) * dt_control
    ctrl = osim.PrescribedController()
    ctrl.setName("exogait_replay")
    acts = om.updActuators()
    for i, name in enumerate(names):
        f = osim.PiecewiseConstantFunction()
        for k in range(n_steps):
            f.addPoint(float(times[k]), float(u[k, i]))
        ctrl.addActuator(acts.get(name))
        ctrl.prescribeControlForActuator(name, f)
    for side, s in enumerate(SIDES):
        name = f"cable_{s}"
        if acts.contains(name):
            f = osim.PiecewiseConstantFunction()
            for k in range(n_steps):
                f.addPoint(float(times[k]),
                           0.0 if cable_forces is None else float(cable_forces[k, side]))
            ctrl.addActuator(acts.get(name))
            ctrl.prescribeControlForActuator(name, f)
    om.addController(ctrl)
    state = om.initSystem()
    smap = StateMap(osim, om, state, model)
    smap.write(state, y0)
    qi, ui, muscles, n_dof = smap.qi, smap.ui, smap.muscles, smap.n_dof
    manager = osim.Manager(om)
    manager.setIntegratorMethod(getattr(osim.Manager, f"IntegratorMethod_{integrator}"))
    manager.setIntegratorAccuracy(accuracy)
    state.setTime(0.0)
    manager.initialize(state)
    out = np.zeros((n_steps + 1, 2 * n_dof + 2 * n_mus))

    def read(row: np.ndarray, st: Any) -> None:
        om.realizeVelocity(st)
        q = st.getQ().to_numpy()
        qd = st.getU().to_numpy()
        row[:n_dof] = q[qi]
        row[n_dof:2 * n_dof] = qd[ui]
        for m, mus in enumerate(muscles):
            row[2 * n_dof + m] = mus.getFiberLength(st)
            row[2 * n_dof + n_mus + m] = mus.getActivation(st)

    read(out[0], state)
    for k in range(1, n_steps + 1):
        st = manager.integrate(k * dt_control)
        read(out[k], st)
    return out
