"""How much of a J2 difference is the evaluation's own detail (ninth session, see the README).

Scores the shipped flat-1.0 gait and a challenger (default: the eighth session's
``human9-flat-1.0-control-s58``) under ``human_push`` and under copies of it in which only the
instant of the two 50 N pushes moves (4.4 .. 5.6 s, the shipped value 5.0), the detail of the
evaluation nobody would defend as meaningful. Prints J2 of both and their difference, in percent
of the shipped gait's J2, for each (a fall: a condition of that objective fell), and whether
the challenger would replace the shipped gait by the rule of docs/decisions.md D56; writes them
to OUT.json.

Usage: python optimizations/human10-tie.py OUT.json [CHALLENGER_FOLDER]
"""

import json
import sys
import tempfile
from pathlib import Path

from screening import scorer

from exogait.analysis.human import PUSH_TIMES_S
from exogait.optimize.objectives import objective_path

MARGIN_PERCENT = 0.5  # docs/decisions.md D56

challenger = Path(sys.argv[2] if len(sys.argv) > 2
                  else "optimizations/human9-flat-1.0-control-s58") / "best.params"
text = objective_path("human_push").read_text()
assert text.count("time = 5.0") == 2, "the shipped objective's pushes moved: update this script"
rows = []
with tempfile.TemporaryDirectory() as tmp:
    for t in PUSH_TIMES_S:
        obj = Path(tmp) / f"push_at_{t}.toml"
        obj.write_text(text.replace("time = 5.0", f"time = {t}"))
        j = {}
        for who, params in (("shipped", None), ("challenger", str(challenger))):
            _, j2 = scorer("flat-1.0", str(obj), "gh2010_plus_placement", params)
            r = j2({})
            j[who] = r["J2"]
            j[who + "_fell"] = bool(r.get("fell"))
        j["push_time_s"] = t
        j["difference_percent"] = 100.0 * (j["challenger"] - j["shipped"]) / j["shipped"]
        rows.append(j)
        print(f"push at {t:.1f} s: shipped {j['shipped']:.4f}  challenger {j['challenger']:.4f}"
              f"  difference {j['difference_percent']:+.2f} %"
              f"{'  (a fall)' if j['shipped_fell'] or j['challenger_fell'] else ''}")
at_5 = next(j for j in rows if j["push_time_s"] == 5.0)
falls = [j["push_time_s"] for j in rows if j["challenger_fell"]]
shipped_falls = [j["push_time_s"] for j in rows if j["shipped_fell"]]
replaces = at_5["difference_percent"] < -MARGIN_PERCENT and len(falls) <= len(shipped_falls)
print(f"rule (docs/decisions.md D56): J2 lower by more than {MARGIN_PERCENT} % "
      f"({at_5['difference_percent']:+.2f} %) and falls at no more instants than the shipped "
      f"gait (challenger {falls}, shipped {shipped_falls}): "
      f"{'replaces' if replaces else 'does not replace'} the shipped gait")
with open(sys.argv[1], "w") as f:
    json.dump({"challenger": str(challenger), "margin_percent": MARGIN_PERCENT,
               "replaces": replaces, "rows": rows}, f, indent=1)
    f.write("\n")
