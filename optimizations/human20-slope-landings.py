"""How a gait meets rising ground: each landing of the swing foot on a slope, and the fall.

For a record's best set, and for that set with one reflex parameter multiplied by a factor (as
``human19-scan.py`` changes it, with the same arguments), the record's scenario is simulated 20
s on its own slope plus ``SLOPE_PERCENT`` and on its own slope. For each run it prints how the
run ended (the time of the fall, or that it walked), then every landing of the first
``SHOWN_S`` seconds (a leg the phase machine moves from swing into early stance: a load above
the stance threshold in landing, or in early swing with the foot ahead of the other foot): the
time, the leg, the swing phase it left (early swing: its foot was not yet ahead of the hip;
landing: ahead of it), and the knee and hip flexion at that instant; later landings are
summarised.

The twentieth session's evidence (optimizations/README.md, "How the cheaper gaits fall on +3
%"):
``python optimizations/human20-slope-landings.py optimizations/human17-flat-1.0-s138 K_L1_ILI
0.8 l0_ILI 1.3 K_L_TA 0.7``.

Usage: python optimizations/human20-slope-landings.py FOLDER [NAME FACTOR [FACTOR ...] ...]
"""

import math
import sys
from pathlib import Path

import numpy as np
from screening import parameter_changes, record_scenario

import exogait
from exogait.control import reflex as rf
from exogait.control.phases import EARLY_STANCE, EARLY_SWING, LANDING, PHASE_NAMES

SLOPE_PERCENT = 3.0
DURATION_S = 20.0
SHOWN_S = 3.0
"""Landings after this time are counted, not listed (the falls of the scan come earlier)."""

USAGE = __doc__.strip().splitlines()[-1]


def landings(ts: dict) -> list[tuple[float, str, str, float, float]]:
    """``(time s, leg, phase before, knee flexion deg, hip flexion deg)`` of every landing."""
    t = np.asarray(ts["time_s"])
    out = []
    for leg in ("r", "l"):
        ph = np.asarray(ts[f"{leg}_phase"])
        hit = np.where((ph[1:] == EARLY_STANCE) & ((ph[:-1] == EARLY_SWING)
                                                   | (ph[:-1] == LANDING)))[0] + 1
        for i in hit:
            out.append((float(t[i]), leg, PHASE_NAMES[int(ph[i - 1])].lower(),
                        float(ts[f"{leg}_knee_angle_deg"][i]),
                        float(ts[f"{leg}_hip_angle_deg"][i])))
    return sorted(out)


def describe(model, scenario, w) -> str:
    """The landings of a 20-s run (those after ``SHOWN_S`` summarised) and its end."""
    r = exogait.simulate(model, scenario, w, duration=DURATION_S)
    marks = landings(r.timeseries)
    early = [m for m in marks if m[0] <= SHOWN_S]
    late = [m for m in marks if m[0] > SHOWN_S]
    lines = [f"    {t:5.2f} s {leg} from {ph}: knee {knee:4.1f} deg, hip {hip:4.1f} deg"
             for t, leg, ph, knee, hip in early]
    if late:
        knees = [m[3] for m in late]
        lines.append(f"    then {len(late)} landings, knee {min(knees):.1f}-{max(knees):.1f} "
                     f"deg, {sum(m[2] == 'early_swing' for m in late)} from early swing")
    end = (f"falls at {r.summary['simulated_time_s']:.2f} s" if r.summary["fell"]
           else f"walks {DURATION_S:g} s")
    return "\n".join([f"  {end}", *lines])


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit(USAGE)
    folder = Path(sys.argv[1])
    todo = [(None, 1.0), *parameter_changes(sys.argv[2:], "human20-slope-landings.py", USAGE)]
    model = exogait.load_model()
    name, over, _ = record_scenario(folder)
    scen = exogait.load_scenario(name, over)
    base, _ = exogait.load_params(str(folder / "best.params"), scen)
    own = 100.0 * math.tan(scen.slope)
    up = exogait.load_scenario(name, {**over, "slope_percent": own + SLOPE_PERCENT})
    for pname, factor in todo:
        w = base.copy()
        label = "the record's set"
        if pname is not None:
            w[rf.PARAM_NAMES.index(pname)] *= factor
            label = f"{pname} x{factor:g}"
        print(f"{label}, {own + SLOPE_PERCENT:+g} %:\n{describe(model, up, w)}", flush=True)
        print(f"{label}, {own:+g} %:\n{describe(model, scen, w)}", flush=True)


if __name__ == "__main__":
    main()
