"""Records scored under another objective (tenth session; optimizations/README.md).

For each record FOLDER, scores its ``best.params`` under OBJECTIVE as step 2 of ``exogait
optimize`` would, in the record's scenario with its own settings (controller variant, ``--set``
values) and the objective's own weights (a record's ``--weight`` values are not used: the
``human11-activation`` records weigh a term that ``human_push`` does not have), and prints J2,
each condition's J2 and each term. A FOLDER named ``shipped:SCENARIO`` scores that scenario's
shipped set instead.

Usage: python optimizations/human11-rescore.py OBJECTIVE FOLDER [FOLDER ...]
"""

import sys
from pathlib import Path

from screening import conditions_text, record_scenario, scorer

import exogait

objective = sys.argv[1]
for arg in sys.argv[2:]:
    if arg.startswith("shipped:"):
        name = arg.split(":", 1)[1]
        over, params = {}, None
        variant = exogait.load_scenario(name).reflex_variant
    else:
        name, over, _ = record_scenario(Path(arg))
        variant = over.pop("controller.variant")
        params = str(Path(arg) / "best.params")
    r = scorer(name, objective, variant, params, overrides=over)[1]({})
    terms = ", ".join(f"{k[2:]} {v:.4f}" for k, v in r.items()
                      if k.startswith("J_") and isinstance(v, float))
    print(f"{arg}: J2 {r['J2']:.3f}{' (a condition fell)' if r['fell'] else ''}; "
          f"{conditions_text(r)}; terms {terms}", flush=True)
