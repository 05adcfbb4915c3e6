"""Random screen of the gh2010_pushoff variant's push-off constants on a shipped gait (or of
another variant's parameters: ``--variant NAME`` with a BOX; the ninth session screened the
``gh2010_sol_length`` variant's soleus stretch reflex so).

Draws ``C_LS_SOL`` and ``C_LS_GAS`` (or the parameters of BOX, a JSON object name -> [low,
high]) uniformly in a box, keeps the scenario's shipped values (or PARAMS', "-" for the shipped
set) for every other parameter, and scores each draw with the objective's J2 (every condition,
20 s), as step 2 of ``exogait optimize`` would. Prints the best draws and writes every draw to
OUT.json; the start set itself is scored first, for reference.

Usage: python optimizations/human6-screen.py [--variant NAME] SCENARIO OBJECTIVE SEED N OUT.json
       [PARAMS [BOX]]
"""

import json
import sys

import numpy as np
from screening import scorer

args = sys.argv[1:]
variant = "gh2010_pushoff"
if args[:1] == ["--variant"]:
    variant, args = args[1], args[2:]
scenario, objective, seed, n, out = args[:5]
params = args[5] if len(args) > 5 and args[5] != "-" else None
_, j2 = scorer(scenario, objective, variant, params)
rng = np.random.default_rng(int(seed))
box = {"C_LS_SOL": (-0.05, 0.3), "C_LS_GAS": (-0.15, 0.2)}
if len(args) > 6:
    box = json.loads(args[6])


ref = j2({})
print("start set: J2", round(ref["J2"], 4), "effort", round(ref["J_effort"], 4), "fell",
      ref.get("fell"))
draws = []
for _ in range(int(n)):
    c = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in box.items()}
    e = j2(c)
    draws.append({"J2": e["J2"], "J_effort": e["J_effort"], "fell": bool(e.get("fell")),
                  "params": c})
draws.sort(key=lambda x: x["J2"])
for x in draws[:10]:
    print(round(x["J2"], 4), round(x["J_effort"], 3), x["fell"],
          {k: round(v, 3) for k, v in x["params"].items()})
with open(out, "w") as f:
    json.dump({"variant": variant, "reference_J2": ref["J2"],
               "reference_J_effort": ref["J_effort"], "draws": draws}, f, indent=1)
