"""How low the first swings pass, and whether that decides the +3 % condition (twenty-ninth
session; optimizations/README.md, docs/decisions.md D69).

For each run folder given (its ``best.params`` in the scenario and controller variant it ran),
the gait and N random changes of it (``screening.changed_sets``: a CMA-ES sample at sigma = REL,
as ``human28-slope-knife-edge.py``) walk 20 s from the shipped initial state on the record's own
slope and on +3 % around it. For each run, the swinging foot's clearance (mm; the lowest of its
contact spheres above the plane, as the ``swing_clearance`` quantity reads it: swing phases, the
feet within ``MID_SWING_WINDOW_M`` fore-aft) at the first three passes (``--passes``) of one
foot by the other (the left leg starts in swing, so the first pass is the left's, the second the
right's first swing), and whether it fell. Prints one table row per record and slope: the
passes of the unchanged gait, how many changed gaits fell, and how many of those and of the
others scraped (a pass below 0 mm) in the passes read.

Usage: python optimizations/human29-first-swing-clearance.py [--rel REL] [--n N] [--seed S]
       [--passes P] FOLDER ...
"""

import argparse
import math
from pathlib import Path

import numpy as np
from screening import add_change_arguments, changed_sets, record_best

import exogait
from exogait.control.phases import EARLY_SWING
from exogait.core.layout import MID_SWING_WINDOW_M, Grf
from exogait.simulation import Simulation

N_PASSES = 3
DURATION_S = 20.0


def first_passes(model, scen, w, n_passes: int = N_PASSES) -> list[float]:
    """Clearance, mm, of the swinging foot at each of its first ``n_passes`` passes of the
    other."""
    sim = Simulation(model, scen, w)
    d = sim.data
    n_sph = d.work.grf.shape[0] // 2
    low: list[float | None] = [None, None]
    out: list[float] = []
    while not sim.done and len(out) < n_passes:
        sim.step(1)
        for side in (0, 1):
            passing = d.phases[side] >= EARLY_SWING and abs(
                d.foot_offset[side] - d.foot_offset[1 - side]) <= MID_SWING_WINDOW_M
            if passing:
                c = -float(np.max(d.work.grf[side * n_sph:(side + 1) * n_sph, Grf.DEPTH]))
                low[side] = c if low[side] is None else min(low[side], c)
            elif low[side] is not None:
                out.append(1000.0 * low[side])
                low[side] = None
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    add_change_arguments(ap, rel=0.01)
    ap.add_argument("--passes", type=int, default=N_PASSES, help="passes read per run")
    a = ap.parse_args()
    model = exogait.load_model()
    print("| record | slope | first passes of the unchanged gait (mm) | changed gaits fallen "
          "| scraped among the fallen | scraped among the others |")
    print("| --- | --- | --- | --- | --- | --- |")
    for f in a.folders:
        scen, name, over, w0 = record_best(Path(f))
        base = 100.0 * math.tan(scen.slope)
        draws = changed_sets(w0, scen.reflex_variant, a.rel, a.n, a.seed)
        for off in (0.0, 3.0):
            s = exogait.load_scenario(name, {**over, "slope_percent": base + off})
            rows = [(first_passes(model, s, w, a.passes),
                     exogait.simulate(model, s, w, duration=DURATION_S).summary["fell"])
                    for w in draws]
            fallen = [p for p, fell in rows[1:] if fell]
            others = [p for p, fell in rows[1:] if not fell]
            scraped = [sum(1 for p in g if p and min(p) < 0.0) for g in (fallen, others)]
            passes = ", ".join(f"{x:.1f}" for x in rows[0][0])
            ended = "fell" if rows[0][1] else "walks"
            print(f"| `{Path(f).name}` | {base + off:+g} % | {passes} ({ended}) "
                  f"| {len(fallen)} of {a.n} | {scraped[0]} of {len(fallen)} "
                  f"| {scraped[1]} of {len(others)} |", flush=True)


if __name__ == "__main__":
    main()
