"""How narrowly a gait passes the slope conditions of ``human_push`` (twenty-eighth session;
optimizations/README.md).

For each run folder given (its ``best.params`` in the scenario and controller variant it ran),
draws N small random changes of the parameters its variant searches, each parameter moved by
``REL`` times its search-space scale (``exogait.optimize.space.scales``: max(|w|, 0.05); the
step size sigma = REL of CMA-ES, the search's own metric), and simulates each, and the gait
unchanged, for 20 s on the record's slope and on +-3 % around it (the ``up3`` and ``down3``
conditions of ``human_push``, which start from the same initial state as the nominal run). Prints
how many of them fall on each slope and when. With ``--noise SD`` the parameters stay as they
are and the N runs draw instead seeded motor noise (D54: sd ``SD`` added to every excitation
every 5 ms; seeds 1 .. N).

Usage: python optimizations/human28-slope-knife-edge.py [--rel REL | --noise SD] [--n N]
       [--seed S] FOLDER ...
"""

import argparse
import math
from pathlib import Path

from screening import add_change_arguments, changed_sets, record_best

import exogait

OFFSETS_PERCENT = (3.0, 0.0, -3.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    add_change_arguments(ap, rel=0.0025)
    ap.add_argument("--noise", type=float, default=0.0, help="motor noise sd instead of changes")
    a = ap.parse_args()
    model = exogait.load_model()
    print("| record | step | slope offset | fell (of the changed) | unchanged falls "
          "| fall times (s) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for f in a.folders:
        scen, name, over, w0 = record_best(Path(f))
        base = 100.0 * math.tan(scen.slope)
        if a.noise > 0.0:  # the same parameters, motor noise seeded 1 .. n (0: none)
            draws = [w0] * (a.n + 1)
            noises = [{}] + [{"noise.excitation_sd": a.noise, "noise.seed": k}
                             for k in range(1, a.n + 1)]
        else:
            draws = changed_sets(w0, scen.reflex_variant, a.rel, a.n, a.seed)
            noises = [{}] * (a.n + 1)
        step = f"noise {a.noise:g}" if a.noise > 0.0 else f"{a.rel:g}"
        for off in OFFSETS_PERCENT:
            ends = []
            for w, noise in zip(draws, noises, strict=True):
                s = exogait.load_scenario(name, {**over, "controller.delays": True,
                                                 "slope_percent": base + off, **noise})
                r = exogait.simulate(model, s, w, duration=20.0)
                ends.append(float(r.timeseries["time_s"][-1]) if r.summary["fell"] else None)
            falls = sorted(round(e, 2) for e in ends[1:] if e is not None)
            print(f"| `{Path(f).name}` | {step} | {off:+.0f} % | {len(falls)} of {a.n} | "
                  f"{'yes' if ends[0] is not None else 'no'} | "
                  f"{', '.join(map(str, falls)) or '-'} |", flush=True)


if __name__ == "__main__":
    main()
