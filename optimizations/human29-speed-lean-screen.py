"""The stance trunk reference moved with the speed, screened on a record (twenty-ninth session;
optimizations/README.md, docs/decisions.md D70).

For the run folder given (a ``gh2010_load_balance`` record, or a ``gh2010_vasti_late`` one:
its ``best.params`` in its scenario), sets the ``gh2010_speed_lean`` variant (for the second,
``gh2010_speed_lean_vasti``, which keeps its late-stance vasti constant) with ``K_V_UB`` at
each value given
(``v0_UB`` the scenario's target speed) and prints J2 under ``human_push`` (five 20-s
conditions), the effort term, and how many of 16 random changes of the record (REL 0.01, the
draws of ``human28-slope-knife-edge.py`` in the record's own variant, the gain held) fall in
20 s on +3 %, on the record's slope and on -3 %.

Usage: python optimizations/human29-speed-lean-screen.py FOLDER K_V_UB ...
"""

import math
import sys
from pathlib import Path

from screening import changed_sets, record_best, scorer

import exogait
from exogait.control import reflex as rf

REL, N, SEED = 0.01, 16, 11
OFFSETS_PERCENT = (3.0, 0.0, -3.0)
#: the record's variant -> the one with the speed-set trunk reference added (D70)
WITH_SPEED_LEAN = {"gh2010_load_balance": "gh2010_speed_lean",
                   "gh2010_vasti_late": "gh2010_speed_lean_vasti"}


def main(args: list[str]) -> None:
    usage = "usage: python optimizations/human29-speed-lean-screen.py FOLDER K_V_UB ..."
    if len(args) < 2:
        sys.exit(usage)
    try:
        gains = [float(x) for x in args[1:]]
    except ValueError:
        sys.exit(usage)
    folder = Path(args[0])
    model = exogait.load_model()
    scen, name, over, w0 = record_best(folder)
    variant = WITH_SPEED_LEAN.get(scen.reflex_variant)
    if variant is None:
        sys.exit(f"{folder}: a record of {' or '.join(WITH_SPEED_LEAN)} is needed, not "
                 f"{scen.reflex_variant}")
    over = {**over, "controller.variant": variant, "controller.delays": True}
    base = 100.0 * math.tan(scen.slope)
    _, j2 = scorer(name, "human_push", variant, str(folder / "best.params"))
    slopes = [exogait.load_scenario(name, {**over, "slope_percent": base + off})
              for off in OFFSETS_PERCENT]
    draws = changed_sets(w0, scen.reflex_variant, REL, N, SEED)[1:]
    v0 = scen.target_speed
    print(f"`{folder.name}` under `{variant}`, v0_UB = {v0:g} m/s\n")
    print("| K_V_UB (rad s/m) | J2 | fell | effort | changed sets fallen on +3 % / own slope / "
          "-3 % (of 16) |")
    print("| --- | --- | --- | --- | --- |")
    for k in gains:
        change = {"K_V_UB": k, "v0_UB": v0}
        r = j2(change)
        falls = []
        for s in slopes:
            n = 0
            for d in draws:
                d = d.copy()
                d[rf.Param.K_V_UB], d[rf.Param.V0_UB] = k, v0
                n += exogait.simulate(model, s, d, duration=20.0).summary["fell"]
            falls.append(n)
        print(f"| {k:g} | {r['J2']:.3f} | {r['fell']} | {r['J_effort']:.3f} | "
              f"{' / '.join(map(str, falls))} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
