"""A start for the gh2010_load_balance variant (tenth session; docs/decisions.md D59).

That variant multiplies the stance trunk feedback of HAM, GLU and ILI by the leg's load, which
is below 1 BW through most of early stance and liftoff, so a gait tuned without the factor
balances its trunk more weakly under it (the flat-1.0 gait shipped in the tenth session falls
in four of the five ``human_push`` conditions). This scores the scenario's shipped set (at the
time it runs: the tenth session's outputs are of ``human8-flat-1.0-s46-s48``, the eleventh's
of ``human10-flat-1.1-push2`` and ``human10-uphill-1.0-push2``, the twelfth's of
``human10-flat-0.9-push2`` and ``human10-uphill-1.0-push2``) with those six trunk gains
(``K_q_HAM``, ``K_dq_HAM``, ``K_q_GLU``, ``K_dq_GLU``, ``K_q1_ILI``, ``K_dq1_ILI``) multiplied
by WRITE and by each further FACTOR, under OBJECTIVE as step 2 of ``exogait optimize`` would,
prints J2 and each condition's, and writes the set of WRITE to OUT.params (the search's start).

Usage: python optimizations/human11-scale.py SCENARIO OBJECTIVE OUT.params WRITE [FACTOR ...]
"""

import sys

from screening import conditions_text, scorer

from exogait.control import reflex as rf
from exogait.io.params import write_params

TRUNK_GAINS = ("K_q_HAM", "K_dq_HAM", "K_q_GLU", "K_dq_GLU", "K_q1_ILI", "K_dq1_ILI")


def scaled(w0, factor: float) -> dict[str, float]:
    """The six stance trunk gains of ``w0`` times ``factor``."""
    return {n: w0[rf.PARAM_NAMES.index(n)] * factor for n in TRUNK_GAINS}


scenario, objective, out, write = sys.argv[1:5]
w0, j2 = scorer(scenario, objective, "gh2010_load_balance")
for factor in (float(x) for x in sys.argv[4:]):
    r = j2(scaled(w0, factor))
    print(f"x{factor}: J2 {r['J2']:.3f}{' (a condition fell)' if r['fell'] else ''}; "
          f"{conditions_text(r)}", flush=True)
w = w0.copy()
for name, value in scaled(w0, float(write)).items():
    w[rf.PARAM_NAMES.index(name)] = value
write_params(out, rf.array_to_params(w),
             header=f"{scenario}'s shipped set, stance trunk gains x{write} "
             "(optimizations/human11-scale.py)")
