"""One-parameter screens of the shipped flat-1.0 set (eighth session, optimizations/README.md).

Scores, with the shipped ``human_push`` objective as step 2 would (``screening.scorer``: every
condition, 20 s), the shipped set with ``l0_ILI`` or ``l0_HAM`` changed; and simulates 20 s on
flat ground the set with the stance trunk gains (``K_q``, ``K_dq``) of HAM and of GLU scaled,
recording whether it falls, its cost of transport and its mean speed. Writes every result to
OUT.json.

Usage: python optimizations/human9-screen.py OUT.json
"""

import itertools
import json
import sys

from screening import scorer

import exogait
from exogait.control import reflex as rf

out = {}
w0, j2 = scorer("flat-1.0", "human_push", "gh2010_plus_placement")
d0 = dict(zip(rf.PARAM_NAMES, w0.tolist(), strict=True))
out["start"] = {"J2": j2({})["J2"], "l0_ILI": d0["l0_ILI"], "l0_HAM": d0["l0_HAM"]}
out["l0_ILI"] = []
for v in (0.41, 0.45, 0.5):
    r = j2({"l0_ILI": v})
    out["l0_ILI"].append({"value": v, "J2": r["J2"], "fell": bool(r.get("fell"))})
out["l0_HAM"] = []
for v in (1.9, 1.5, 1.3, 1.2, 1.1, 1.0):
    r = j2({"l0_HAM": v})
    out["l0_HAM"].append({"value": v, "J2": r["J2"], "fell": bool(r.get("fell"))})

model = exogait.load_model()
scen = exogait.load_scenario("flat-1.0")
out["trunk_gains"] = []
for sh, sg in itertools.product((0.6, 0.7, 0.8, 0.9, 1.0), (1.0, 1.5, 2.0, 2.5, 3.0)):
    d = dict(d0)
    for k in ("K_q_HAM", "K_dq_HAM"):
        d[k] = d0[k] * sh
    for k in ("K_q_GLU", "K_dq_GLU"):
        d[k] = d0[k] * sg
    s = exogait.simulate(model, scen, exogait.params_to_array(d), duration=20.0,
                         record=False).summary
    out["trunk_gains"].append({"HAM_scale": sh, "GLU_scale": sg, "fell": bool(s["fell"]),
                               "cot_J_per_kg_m": s["cost_of_transport_J_per_kg_m"],
                               "mean_speed_m_s": s["mean_speed_m_s"]})
with open(sys.argv[1], "w") as f:
    json.dump(out, f, indent=1)
    f.write("\n")
for k in ("start", "l0_ILI", "l0_HAM"):
    print(k, out[k])
walk = [g for g in out["trunk_gains"] if not g["fell"]]
print("trunk gains: walks", len(walk), "of", len(out["trunk_gains"]), "speed",
      min(g["mean_speed_m_s"] for g in walk), max(g["mean_speed_m_s"] for g in walk),
      "CoT", min(g["cot_J_per_kg_m"] for g in walk), max(g["cot_J_per_kg_m"] for g in walk))
