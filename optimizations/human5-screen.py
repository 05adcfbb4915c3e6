"""Random screen of the gh2010_plus_placement swing terms on a shipped gait (human5-* records).

Draws the nine placement parameters uniformly in a box, keeps the scenario's shipped values for
the paper's 29, and scores each draw with the objective's J2 (every condition, 20 s), as step 2
of ``exogait optimize`` would. Prints the best draws and writes them to OUT.json; zero gains are
the shipped gait itself, scored first for reference.

Usage: python optimizations/human5-screen.py SCENARIO OBJECTIVE SEED N OUT.json [PARAMS]

PARAMS defaults to the scenario's shipped set; the records were made on the sets shipped
before them: optimizations/human2-flat-1.0/best.params and human2-uphill-1.0-c/best.params.
"""

import json
import sys

import numpy as np
from screening import scorer

scenario, objective, seed, n, out = sys.argv[1:6]
_, j2 = scorer(scenario, objective, "gh2010_plus_placement",
               sys.argv[6] if len(sys.argv) > 6 else None)
rng = np.random.default_rng(int(seed))
box = {"phi0_SW": (0.0, 0.45), "C_d_SW": (0.0, 1.0), "C_v_SW": (0.0, 0.3),
       "K_p_ILI_SW": (0.0, 0.4), "K_d_ILI_SW": (0.0, 0.08), "K_p_GLU_SW": (0.0, 0.4),
       "K_d_GLU_SW": (0.0, 0.03), "K_p_HAM_SW": (0.0, 0.5), "dphi_HAM_SW": (-0.1, 0.3)}
gains = ("K_p_ILI_SW", "K_d_ILI_SW", "K_p_GLU_SW", "K_d_GLU_SW", "K_p_HAM_SW")


ref = j2({k: 0.0 for k in gains})
print("shipped gait (zero gains): J2", round(ref["J2"], 4), "fell", ref.get("fell"))
draws = []
for _ in range(int(n)):
    c = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in box.items()}
    e = j2(c)
    draws.append({"J2": e["J2"], "fell": bool(e.get("fell")), "params": c})
draws.sort(key=lambda x: x["J2"])
for x in draws[:10]:
    print(round(x["J2"], 4), x["fell"], {k: round(v, 3) for k, v in x["params"].items()})
with open(out, "w") as f:
    json.dump({"reference_J2": ref["J2"], "draws": draws[:50]}, f, indent=1)
