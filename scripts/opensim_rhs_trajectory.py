"""exogait's right-hand side against OpenSim's at exogait's own states along a run.

The oracle tests (tests/test_opensim_oracle.py) compare the two models at random states; this
script compares them where a gait actually goes. It runs a scenario in paper mode (RK4, 100
substeps of its 5 ms control step), and at every ``--every``-th substep state it evaluates
exogait's full derivative (interaction included) and OpenSim's on the exported model at the
same state and excitations: generalised accelerations, fibre velocities and activation rates.
It prints each sample whose difference exceeds the thresholds and the maxima, and the
generalised-force difference M (u'_OpenSim - u'_exogait) there.

This is how the seventeenth session found the knee-limit difference behind the OpenSim replay
differences of the load-scaled balance gaits (docs/performance.md, "At fine steps"; D8).

Usage: python scripts/opensim_rhs_trajectory.py [--scenario flat-1.0] [--duration 0.2]
       [--every 10] [--params FILE]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

from exogait.dynamics.system import IA, ILM, IV, NY, derivative, rk4_step
from exogait.interop.opensim_model import COORDINATE_NAMES, export_model, import_opensim
from exogait.interop.opensim_replay import StateMap, muscle_names
from exogait.model.loader import N_DOF, load_model
from exogait.scenario import load_scenario
from exogait.simulation import Simulation

#: report a sample above these differences (rad/s^2; m/s; 1/s)
UDOT_TOL = 1e-6
FIBER_TOL = 1e-8
ACT_TOL = 1e-9


class OsimRhs:
    """OpenSim's derivatives of the exported model at a given exogait state and excitation."""

    def __init__(self, path: Path, model):
        self.osim = import_opensim()
        self.osim.Logger.setLevelString("error")
        self.a_min = model.a_min
        self.om = self.osim.Model(str(path))
        self.state = self.om.initSystem()
        self.map = StateMap(self.osim, self.om, self.state, model)
        self.names = muscle_names(model)
        acts = self.om.getActuators()
        self.act_index = {acts.get(i).getName(): i for i in range(acts.getSize())}

    def __call__(self, y: np.ndarray, exc: np.ndarray):
        """(u', fibre velocities, activation rates) in exogait's order."""
        st, om = self.state, self.om
        self.map.write(st, y)
        om.realizeVelocity(st)
        ctl = om.getControls(st)
        # every actuator of the export is scalar, so its set index is its control index
        for i in range(ctl.size()):
            ctl.set(i, 0.0)  # cables and devices off, as in the shipped scenarios
        for k, n in enumerate(self.names):
            ctl.set(self.act_index[n], float(max(exc[k], self.a_min)))  # exogait's floor
        om.setControls(st, ctl)
        om.realizeAcceleration(st)
        ud = st.getUDot().to_numpy()[self.map.ui]
        vm = np.array([m.getFiberVelocity(st) for m in self.map.muscles])
        ad = np.array([m.getStateVariableDerivativeValue(st, "activation")
                       for m in self.map.muscles])
        return ud, vm, ad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="flat-1.0")
    ap.add_argument("--params", default=None, help="a parameter file instead of the scenario's")
    ap.add_argument("--duration", type=float, default=0.2, help="s")
    ap.add_argument("--every", type=int, default=10, help="compare every n-th substep")
    args = ap.parse_args(argv)

    model = load_model()
    overrides = {"params": str(Path(args.params).resolve())} if args.params else {}
    sim = Simulation(model, load_scenario(args.scenario, overrides), mode="paper",
                     substeps=100)
    m, d = sim.model, sim.data
    P, W = m.phys, d.work
    if m.slope != 0.0:  # the export's platform is level
        print(f"{args.scenario}: a sloped scenario; the exported model is level", file=sys.stderr)
        return 2
    h = m.dt_control / m.n_substeps
    with tempfile.TemporaryDirectory() as tmp:
        rhs = OsimRhs(export_model(model, Path(tmp) / "m.osim"), model)
    dy = np.zeros(NY)
    scratch = [np.zeros(NY) for _ in range(5)]
    worst = np.zeros(3)
    n_samples = 0
    for k in range(int(round(args.duration / m.dt_control))):
        y = d.y.copy()
        sim.step(1)  # the controller's excitations for this step, and the state after it
        exc = d.excitation.copy()
        controls = d.controls.copy()
        if np.any(controls != 0.0):  # OpenSim gets no cable or actuator commands here
            print(f"{args.scenario}: a device command at step {k}; compare a transparent "
                  "exoskeleton only", file=sys.stderr)
            return 2
        for sub in range(m.n_substeps):
            if sub % args.every == 0:
                derivative(P, W, y, exc, controls, m.slope, True, dy)
                ud, vm, ad = rhs(y, exc)
                err = (np.abs(ud - dy[IV:IV + N_DOF]), np.abs(vm - dy[ILM:IA]),
                       np.abs(ad - dy[IA:]))
                worst = np.maximum(worst, [e.max() for e in err])
                n_samples += 1
                if err[0].max() > UDOT_TOL or err[1].max() > FIBER_TOL or err[2].max() > ACT_TOL:
                    tau = W.D @ (ud - dy[IV:IV + N_DOF])
                    j = int(err[0].argmax())
                    print(f"t {k * m.dt_control + sub * h:.5f} s: u' {err[0].max():.3e} "
                          f"({COORDINATE_NAMES[j]}), fibre {err[1].max():.3e}, activation "
                          f"{err[2].max():.3e}; M du' = {np.array2string(tau, precision=4)}")
            rk4_step(P, W, y, exc, controls, m.slope, h, *scratch)
        # the replayed substeps must be the run's own (up to the Newton solves' tolerance: the
        # extra evaluations move their warm starts)
        if not np.allclose(y, d.y, rtol=0.0, atol=1e-10):
            print(f"step {k}: the replayed substeps differ from the run", file=sys.stderr)
            return 1
    print(f"{n_samples} samples; max |u' difference| {worst[0]:.3e} rad/s^2 (or m/s^2), "
          f"fibre velocity {worst[1]:.3e} m/s, activation rate {worst[2]:.3e} 1/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
