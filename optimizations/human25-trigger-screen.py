"""A grid of the ``gh2010_speed_trigger`` variant's four parameters on a record's best set.

The twenty-fifth session's test of the hypothesis that robustness need not cost energy on every
stride (optimizations/README.md, "A response only when the speed is lost"): the record's
``best.params`` run as the ``gh2010_speed_trigger`` variant (decisions.md D67), whose stance hip
extensors and swing ILI respond to the centre of mass' speed only outside a dead band, scored
under an objective file as step 2 of ``exogait optimize`` scores it. One row per grid point:
J2, which conditions fell (a condition's J2 above ``FELL_J2``, the objective's fall penalty
showing), and the nominal effort term.

The grid, on the record DIR under the objective OBJ, is every combination of ``K_EXT_TR`` and
``K_ILI_TR`` in ``GAINS`` (or the comma-separated ``--gains``) with ``dv_TR`` in ``BANDS`` (or
``--bands``); ``v0_TR`` is the scenario's target speed. Rows are written to OUT (JSON,
atomically) and printed best first.

Usage: python optimizations/human25-trigger-screen.py [--gains G,..] [--bands B,..] DIR OBJ OUT
"""

import itertools
import json
import sys
from pathlib import Path

from screening import record_scenario, scorer

import exogait
from exogait.interop._io import atomic_write_text

GAINS = (-2.0, -0.5, 0.0, 0.5, 2.0)
BANDS = (0.1, 0.15, 0.2)
FELL_J2 = 50.0  # the effort-robust objective adds 100 to a condition's J2 when it falls

USAGE = __doc__.strip().splitlines()[-1]


def main(argv: list[str]) -> int:
    gains, bands = GAINS, BANDS
    while argv and argv[0] in ("--gains", "--bands") and len(argv) > 1:
        values = tuple(float(x) for x in argv[1].split(","))
        gains, bands = (values, bands) if argv[0] == "--gains" else (gains, values)
        argv = argv[2:]
    if len(argv) != 3:
        print(USAGE, file=sys.stderr)
        return 2
    folder, objective, out = Path(argv[0]), argv[1], Path(argv[2])
    name, over, _ = record_scenario(folder)
    over = {**over, "controller.variant": "gh2010_speed_trigger"}
    v0 = exogait.load_scenario(name, over).target_speed
    _, j2 = scorer(name, objective, "gh2010_speed_trigger", params=str(folder / "best.params"),
                   overrides=over)
    rows = []
    for k_ext, k_ili, dv in itertools.product(gains, gains, bands):
        change = {"K_EXT_TR": k_ext, "K_ILI_TR": k_ili, "v0_TR": v0, "dv_TR": dv}
        res = j2(change)
        fell = [k[3:] for k, v in res.items() if k.startswith("J2_") and v > FELL_J2]
        rows.append({**change, "J2": res["J2"], "fell": fell,
                     "J_effort_nominal": res.get("J_effort")})
        print(f"K_EXT {k_ext:+.1f} K_ILI {k_ili:+.1f} dv {dv:.2f}: J2 {res['J2']:.3f} "
              f"fell {','.join(fell) or '-'}", flush=True)
    rows.sort(key=lambda r: r["J2"])
    atomic_write_text(out, json.dumps({"record": str(folder), "objective": objective,
                                       "gains": gains, "bands": bands, "rows": rows},
                                      indent=1) + "\n")
    for r in rows[:10]:
        print(r)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
