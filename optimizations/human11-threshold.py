"""The shipped gait of a scenario, not re-optimised, at other stance load thresholds (tenth
session; optimizations/README.md).

For each THRESHOLD (BW; the scenario's ``controller.load_threshold``, 0.1 in the shipped
scenarios), scores the scenario's shipped set under OBJECTIVE as step 2 of ``exogait optimize``
would (J2 and each condition's) and simulates it 20 s on the scenario itself, printing the
measures of ``record_card.py``: cadence, cost of transport, ankle plantarflexion at toe-off,
the second vertical GRF peak, the stance knee peak and the flat targets missed.

Usage: python optimizations/human11-threshold.py SCENARIO OBJECTIVE THRESHOLD [THRESHOLD ...]
"""

import sys

from screening import conditions_text, scorer

import exogait
from exogait.analysis.human import gait_measures, verdicts

scenario, objective = sys.argv[1:3]
model = exogait.load_model()
bw = model.total_mass * model.gravity
variant = exogait.load_scenario(scenario).reflex_variant
for threshold in (float(x) for x in sys.argv[3:]):
    over = {"controller.load_threshold": threshold}
    w, j2 = scorer(scenario, objective, variant, overrides=over)
    r = j2({})
    line = f"{threshold} BW: J2 {r['J2']:.3f}{' (a condition fell)' if r['fell'] else ''}; " \
           f"{conditions_text(r)}"
    scen = exogait.load_scenario(scenario, {"controller.variant": variant,
                                            "controller.delays": True, **over})
    sim = exogait.simulate(model, scen, w, duration=20.0)
    if sim.summary["fell"]:
        print(f"{line}; on {scenario}: falls at {sim.summary['simulated_time_s']:.1f} s")
        continue
    g = gait_measures(sim.timeseries, model.human_mass, bw, human_mass=model.human_mass)
    s = g.scalars
    missed = [k for k, (_, ok) in verdicts(g).items() if not ok]
    print(f"{line}; on {scenario}: cadence {s['cadence_steps_per_min']:.1f}, CoT "
          f"{sim.summary['cost_of_transport_J_per_kg_m']:.3f}, PF toe-off "
          f"{s['ankle_plantarflexion_at_toe_off_deg']:.2f} deg, 2nd GRF peak "
          f"{s['grf_second_peak_bw']:.3f} BW, stance knee {s['stance_knee_peak_deg']:.1f} deg, "
          f"targets missed {len(missed)}", flush=True)
