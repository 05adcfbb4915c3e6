"""Which stored study runs hold a foot bounce: the gait cycles each run loses to the bounce rule.

For every run of every study folder given (default: all under ``studies/``), the per-point time
series (``points/*/fixed.csv``, ``adapted.csv``; written by ``exogait study``, not committed)
is read, and each leg's heel strikes are found twice: keeping every contact of 30 ms or more
(``min_swing_s = 0``, the rule before the twenty-second session) and with ``leg_events``'
default, which takes a contact that starts less than ``MIN_SWING_S`` after the foot left the
ground as the same stance. A line is printed for each leg run whose count differs, then per
study the number of runs and of leg runs that differ. The study metrics read the right leg
(``exogait.study.metrics.mean_cycles``), so a study whose right-leg counts do not differ gives
the same ``study.csv`` and figures under either rule.

The twenty-second session's evidence (optimizations/README.md): ``python
optimizations/human22-study-bounces.py`` before the studies were re-run.

Usage: python optimizations/human22-study-bounces.py [STUDY_FOLDER ...]
"""

import sys
from pathlib import Path

import numpy as np

from exogait.analysis.gait import MIN_SWING_S, leg_events
from exogait.model.loader import SIDES
from exogait.study.metrics import DT_ROW


def leg_strikes(table: np.ndarray, side: str, min_swing_s: float) -> int:
    """The number of heel strikes of one leg of a stored run under a minimum swing."""
    force = table[f"{side}_heel_grf_normal_N"] + table[f"{side}_toe_grf_normal_N"]
    return len(leg_events(force, DT_ROW, min_swing_s=min_swing_s).heel_strikes)


def main(folders: list[Path]) -> None:
    for study in folders:
        runs = changed = changed_right = 0
        if not (study / "points").is_dir():
            print(f"{study}: no points/ folder (not a study folder, or its runs were cleaned up)")
            continue
        for point in sorted(p for p in (study / "points").iterdir() if p.is_dir()):
            for path in sorted(point.glob("*.csv")):
                table = np.genfromtxt(path, delimiter=",", names=True)
                runs += 1
                for side in SIDES:
                    before = leg_strikes(table, side, 0.0)
                    now = leg_strikes(table, side, MIN_SWING_S)
                    if before != now:
                        changed += 1
                        changed_right += side == "r"
                        print(f"{study.name} point {point.name} {path.stem} leg {side}: "
                              f"{before} -> {now} heel strikes")
        print(f"{study.name}: {runs} runs, {changed} leg runs differ ({changed_right} right)")


if __name__ == "__main__":
    args = [Path(a) for a in sys.argv[1:]]
    main(args or sorted(p for p in Path("studies").iterdir() if p.is_dir()))
