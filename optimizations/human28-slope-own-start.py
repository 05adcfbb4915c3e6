"""Does a gait fall on +3 % because of the slope or because of the start? (twenty-eighth
session; optimizations/README.md)

The ``up3`` condition of ``human_push`` starts the walk on the rising plane from the shipped
initial state ``gait10`` (a flat-ground walking state, not the gait's own), so its first strides
are a start-up transient on a slope. Here each gait (a record's ``best.params``, and N small
random changes of it, as in ``human28-slope-knife-edge.py``) walks 10 s on the record's own
ground; then its whole state (body, muscles, delayed sensors, gait phases) at the control step
of its next stride whose joint angles are nearest ``gait10``'s is carried onto the plane 3 %
steeper, moved forward so that the pelvis is at x = 0 as in ``gait10`` (the plane passes
through the origin), raised or lowered so that its lowest contact sphere keeps the clearance it
had, with its velocity turned along the plane as the initial state's is; and walks on for 10 s.
Prints, per record, how many of the gaits fall so (with the time after the carry-over) and how
many fall in ``up3`` as the objective runs it (from ``gait10``, 20 s).

With ``--trace``, prints instead the unchanged gait's forward speed of the centre of mass
(m/s, every 0.5 s after the carry-over) and how its run ended.

Usage: python optimizations/human28-slope-own-start.py [--rel REL] [--n N] [--seed S]
       [--offset PERCENT] [--trace] FOLDER ...
"""

import argparse
import math
from pathlib import Path

import numpy as np
from screening import add_change_arguments, changed_sets, record_best

import exogait
from exogait.core.model import DT_CONTROL
from exogait.dynamics.system import IQ, IV, make_params, make_work
from exogait.model.loader import COORDINATES
from exogait.simulation import INITIAL_COORDINATE, Simulation, _min_clearance

RUN_IN_S = 10.0     # s walked on the record's own ground before the carry-over
STRIDE_S = 1.4      # s searched after it for the state nearest gait10's posture (> a stride)
AFTER_S = 10.0      # s walked after the carry-over
STEPS_PER_S = round(1.0 / DT_CONTROL)
JOINTS = ("q_UB", "r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle")


def own_start(model, scen, w):
    """The state nearest ``gait10`` over the stride after RUN_IN_S on the record's ground, or
    None when the gait falls before."""
    ref = np.array([scen.initial_state["values"][INITIAL_COORDINATE[j]] for j in JOINTS])
    idx = [IQ + COORDINATES.index(j) for j in JOINTS]
    sim = Simulation(model, scen, w)
    sim.step(int(RUN_IN_S * STEPS_PER_S))
    best, best_d = None, math.inf
    for _ in range(int(STRIDE_S * STEPS_PER_S)):
        if sim.done:
            return None
        d = float(np.sum((sim.data.y[idx] - ref) ** 2))
        if d < best_d:
            best, best_d = sim.get_state(), d
        sim.step(1)
    return best


def carried(model, scen_up, state):
    """``state`` moved to x = 0 on the steeper plane of ``scen_up``."""
    st = {k: np.array(v, copy=True) for k, v in state.items()}
    y = st["y"]
    y[IQ + 0] = 0.0
    P, W = make_params(model), make_work(model)
    clear_flat = _min_clearance(P, W, y, 0.0)
    y[IQ + 1] += (clear_flat - _min_clearance(P, W, y, scen_up.slope)) / math.cos(scen_up.slope)
    c, s = math.cos(scen_up.slope), math.sin(scen_up.slope)
    vx, vy = y[IV + 0], y[IV + 1]
    y[IV + 0], y[IV + 1] = c * vx - s * vy, s * vx + c * vy
    return st


def trace(model, folder: Path, offset: float) -> None:
    """The unchanged gait's forward speed every 0.5 s after the carry-over."""
    scen, name, over, w = record_best(folder)
    up = exogait.load_scenario(name, {**over, "slope_percent": offset})
    state = own_start(model, scen, w)
    if state is None:
        print(f"`{folder.name}`: fell on its own ground before the carry-over")
        return
    sim = Simulation(model, up, w)
    sim.set_state(carried(model, up, state))
    t0, speeds = sim.time, []
    while not sim.done and sim.time - t0 < AFTER_S - 1e-9:
        sim.step(STEPS_PER_S // 2)
        speeds.append(f"{sim.outputs['com_vx_m_s']:.2f}")
    print(f"`{folder.name}` ({offset:+g} %): {sim.status.name} after {sim.time - t0:.2f} s; "
          f"speed every 0.5 s: {', '.join(speeds)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    add_change_arguments(ap, rel=0.01)
    ap.add_argument("--offset", type=float, default=3.0,
                    help="slope offset, %% (0: the carry-over alone, a check)")
    ap.add_argument("--trace", action="store_true", help="the unchanged gait's speed only")
    a = ap.parse_args()
    model = exogait.load_model()
    if a.trace:
        for f in a.folders:
            trace(model, Path(f), a.offset)
        return
    print(f"offset {a.offset:+g} %")
    print("| record | step | fell on the steeper plane from gait10 (unchanged) "
          "| fell after the carry-over (unchanged) | fall times after the carry-over (s) "
          "| fell before (flat run-in) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for f in a.folders:
        scen, name, over, w0 = record_best(Path(f))
        if scen.slope != 0.0:
            raise SystemExit(f"{f}: the carry-over assumes a flat record (slope {scen.slope})")
        up = exogait.load_scenario(name, {**over, "slope_percent": a.offset})
        draws = changed_sets(w0, scen.reflex_variant, a.rel, a.n, a.seed)
        gait10, after, times, before = [], [], [], 0
        for k, w in enumerate(draws):
            gait10.append(exogait.simulate(model, up, w, duration=20.0).summary["fell"])
            state = own_start(model, scen, w)
            if state is None:
                before += 1
                after.append(None)
                continue
            sim = Simulation(model, up, w)
            sim.set_state(carried(model, up, state))
            t0 = sim.time
            sim.step(int(AFTER_S * STEPS_PER_S))
            after.append(sim.done)
            if sim.done and k > 0:  # the changed gaits' falls (the unchanged one: --trace)
                times.append(round(sim.time - t0, 2))
        n_after = sum(1 for x in after[1:] if x)
        print(f"| `{Path(f).name}` | {a.rel:g} | {sum(gait10[1:])} of {a.n} ({gait10[0]}) | "
              f"{n_after} of {a.n} ({after[0]}) | {', '.join(map(str, sorted(times))) or '-'} "
              f"| {before} |", flush=True)


if __name__ == "__main__":
    main()
