"""A ``gh2010_speed_trigger`` record scored as found and with its two trigger gains at zero.

The twenty-fifth session's check of whether a search used the speed trigger (decisions.md D67):
the record's ``best.params`` scored under an objective file as step 2 of ``exogait optimize``
scores it (with any ``--weight NAME=VALUE`` as ``exogait optimize --weight``), once as found and
once with ``K_EXT_TR`` and ``K_ILI_TR`` set to zero (the ``gh2010_load_balance`` walk). A
condition whose J2 changes is one in which the trigger fired; a fall adds the objective's
penalty. Prints two lines; writes nothing.

Usage: python optimizations/human25-trigger-off.py [--weight NAME=VALUE ...] DIR OBJ
"""

import sys
from pathlib import Path

from screening import conditions_text, record_scenario, scorer

USAGE = __doc__.strip().splitlines()[-1]


def main(argv: list[str]) -> int:
    weights = {}
    while len(argv) > 1 and argv[0] == "--weight" and "=" in argv[1]:
        key, value = argv[1].split("=", 1)
        weights[key] = float(value)
        argv = argv[2:]
    if len(argv) != 2:
        print(USAGE, file=sys.stderr)
        return 2
    folder, objective = Path(argv[0]), argv[1]
    name, over, _ = record_scenario(folder)
    _, j2 = scorer(name, objective, over["controller.variant"],
                   params=str(folder / "best.params"), weights=weights or None,
                   overrides=over)
    for label, change in (("as found", {}),
                          ("trigger gains 0", {"K_EXT_TR": 0.0, "K_ILI_TR": 0.0})):
        res = j2(change)
        print(f"{label}: J2 {res['J2']:.3f}; {conditions_text(res)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
