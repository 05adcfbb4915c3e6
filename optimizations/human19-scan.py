"""One-parameter changes of a record's best set: how the gait walks, how the objective scores it.

For each named reflex parameter and each factor, the record's ``best.params`` with that one
parameter multiplied by the factor is

* simulated 20 s in the record's scenario: cadence (steps/min), ankle plantarflexion at toe-off
  (deg), second vertical GRF peak (BW), CoT (J/(kg m), summary.json's), or when it falls;
* scored under ``human_push`` as step 2 of ``exogait optimize`` scores it, with the record's
  ``--weight`` changes: J2, each condition's J2; and under its nominal condition alone, with
  the terms before their weights, as ``evaluate_job`` reports them;
* walked on the record's slope plus each of ``SLOPES_PERCENT``: the time of the fall, or 20 s.

The nineteenth session's evidence (optimizations/README.md, "What the +3 % slope condition
costs"): ``python optimizations/human19-scan.py optimizations/human17-flat-1.0-s138 K_L_TA 0.85
0.7 K_L1_ILI 0.8 l0_ILI 1.3``.

The record's own set comes first. A parameter that is zero in the set does not change.

Usage: python optimizations/human19-scan.py FOLDER NAME FACTOR [FACTOR ...] [NAME FACTOR ...]
"""

import json
import math
import sys
import tempfile
from pathlib import Path

from screening import conditions_text, parameter_changes, record_scenario, scorer

import exogait
from exogait.analysis.human import gait_measures
from exogait.control import reflex as rf
from exogait.optimize.objectives import load_objective

SLOPES_PERCENT = (1.5, 2.0, 3.0)
DURATION_S = 20.0


USAGE = __doc__.strip().splitlines()[-1]


def nominal_only(folder: Path) -> Path:
    """A copy of ``human_push`` with its nominal condition only, written into ``folder``."""
    text = load_objective("human_push").text
    cut = text.index("[[condition]]")
    path = folder / "nominal.objective.toml"
    path.write_text(text[:cut] + '[[condition]]\nname = "nominal"\n')
    return path


def main() -> None:
    if len(sys.argv) < 4:
        sys.exit(USAGE)
    folder = Path(sys.argv[1])
    todo = parameter_changes(sys.argv[2:], "human19-scan.py", USAGE)
    if not todo:
        sys.exit(USAGE)
    model = exogait.load_model()
    bw = model.total_mass * model.gravity
    name, over, _ = record_scenario(folder)
    scen = exogait.load_scenario(name, over)
    base, _ = exogait.load_params(str(folder / "best.params"), scen)
    variant = over.get("controller.variant")
    rest = {k: v for k, v in over.items() if k != "controller.variant"}
    weights = json.loads((folder / "config.json").read_text())["config"].get("weights")
    _, j2 = scorer(name, "human_push", variant, str(folder / "best.params"), weights=weights,
                   overrides=rest)
    with tempfile.TemporaryDirectory() as tmp:
        _, j2_nominal = scorer(name, str(nominal_only(Path(tmp))), variant,
                               str(folder / "best.params"), weights=weights, overrides=rest)
    for k, (pname, f) in enumerate([(rf.PARAM_NAMES[0], 1.0), *todo]):
        w = base.copy()
        w[rf.PARAM_NAMES.index(pname)] *= f
        r = exogait.simulate(model, scen, w, duration=DURATION_S)
        if r.summary["fell"]:
            walk = f"falls at {r.summary['simulated_time_s']:.1f} s"
        else:
            s = gait_measures(r.timeseries, model.human_mass, bw,
                              human_mass=model.human_mass).scalars
            walk = (f"cadence {s['cadence_steps_per_min']:.1f}, PF toe-off "
                    f"{s['ankle_plantarflexion_at_toe_off_deg']:.1f} deg, 2nd GRF peak "
                    f"{s['grf_second_peak_bw']:.3f} BW, CoT "
                    f"{r.summary['cost_of_transport_J_per_kg_m']:.2f}")
        score = j2({pname: w[rf.PARAM_NAMES.index(pname)]})
        nominal = j2_nominal({pname: w[rf.PARAM_NAMES.index(pname)]})
        slopes = []
        for dp in SLOPES_PERCENT:
            pct = 100.0 * math.tan(scen.slope) + dp
            sl = exogait.load_scenario(name, {**over, "slope_percent": pct})
            rs = exogait.simulate(model, sl, w, duration=DURATION_S)
            slopes.append(f"+{dp:g} %: {rs.summary['simulated_time_s']:.1f} s")
        label = "the record's set" if k == 0 else f"{pname} x{f:g}"
        terms = ", ".join(f"{k[2:]} {v:.4f}" for k, v in nominal.items()
                          if k.startswith("J_") and abs(v) >= 1e-4)
        print(f"{label}: {walk}\n  J2 {score['J2']:.3f} ({conditions_text(score)})\n  terms "
              f"(nominal) {terms}\n  slopes " + ", ".join(slopes), flush=True)


if __name__ == "__main__":
    main()
