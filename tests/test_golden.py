"""Golden trajectories guard the hot path, hashed bit for bit: a 2 s paper-flat-1.0 run (the
paper's laws, no delays), a 2 s run of the flat-1.0 gait shipped from the seventh to the tenth
session (Geyer & Herr's laws with foot placement, neural delays) and a 2 s run of the
flat-1.0 gait shipped from the eleventh to the fourteenth session (those laws with load-scaled
trunk balance); the two gaits' parameters are kept in ``tests/data``, so shipping a new gait
does not move a hash.

The hash covers the time series columns listed in ``tests/data/golden_columns.txt`` (the 153
columns of the first version, in that order, as float64 bytes), so adding output columns does
not change it, and the objective sums. Change the stored values only in a commit that explains
why the trajectory changed (see docs/performance.md, "golden trajectory").
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from exogait.model.loader import load_model
from exogait.scenario import load_scenario
from exogait.simulation import simulate

COLUMNS = (Path(__file__).parent / "data" / "golden_columns.txt").read_text().split()

GOLDEN = {
    "fast": {
        "sha256": "7be34ea0cc0403e87095ad39f93a084688d4fec5ad17ae75f0b1b5e00b377097",
        "sums": {"steps": 400, "vel_sq_sum": 8.720393874495754, "ankle_excess_sum_rad": 0.0,
                 "grf_excess_sum_bw": 0.07357568185660167,
                 "knee_limit_excess_sum_Nm": 80.09939905335382,
                 "metabolic_energy_J": 794.211347338219,
                 "x_com_start_m": -0.08925173069961846, "x_com_end_m": 2.0431099530850063},
        "distance_m": 2.132361683784625,
    },
    "paper": {
        "sha256": "acc198fbed4824fa71beb60012156e391f5245d4338679a8b6dd6657a3242698",
        "sums": {"steps": 400, "vel_sq_sum": 9.78495760147633, "ankle_excess_sum_rad": 0.0,
                 "grf_excess_sum_bw": 0.35546086507403307,
                 "knee_limit_excess_sum_Nm": 58.32195514188675,
                 "metabolic_energy_J": 787.4392775362992,
                 "x_com_start_m": -0.08925173069961846, "x_com_end_m": 1.9849849064248077},
        "distance_m": 2.074236637124426,
    },
}


def trajectory_hash(columns: list[str], data: np.ndarray) -> str:
    """SHA-256 of the golden columns of a time series, as contiguous float64 bytes."""
    idx = [columns.index(c) for c in COLUMNS]
    block = np.ascontiguousarray(data[:, idx], dtype=np.float64)
    return hashlib.sha256(block.tobytes()).hexdigest()


#: the flat-1.0 gait shipped from the seventh to the tenth session (gh2010_plus_placement),
#: default (fast) mode: pinned in the tenth session from the code before the
#: gh2010_load_balance variant and its load sensor, and unchanged by them
PLACEMENT = {"sha256": "28a28545920e3fbf4ce166fb3c3629629b2d67a3ada015c44300406901cab308",
             "distance_m": 2.1318812338031883, "metabolic_energy_J": 658.9239660565041}
PLACEMENT_PARAMS = Path(__file__).parent / "data" / "golden-flat-1.0-placement.params"

#: the flat-1.0 gait shipped from the eleventh to the fourteenth session
#: (gh2010_load_balance), default mode: pinned when it was shipped
LOAD_BALANCE = {"sha256": "c96b6b319ff71e1b981aed02165740c5ce4e77d6a1e16b747a6867a9412a800e",
                "distance_m": 2.068718887995072, "metabolic_energy_J": 658.2061790927654}
LOAD_BALANCE_PARAMS = Path(__file__).parent / "data" / "golden-flat-1.0-load.params"


def _check(r, ref: dict) -> None:
    assert r.data.shape[0] == 400
    assert r.objective_sums["metabolic_energy_J"] == ref["metabolic_energy_J"]
    assert r.summary["distance_m"] == ref["distance_m"]
    assert trajectory_hash(list(r.columns), r.data) == ref["sha256"]


def test_golden_trajectory_of_the_placement_gait():
    scen = load_scenario("flat-1.0", {"params": str(PLACEMENT_PARAMS),
                                      "controller.variant": "gh2010_plus_placement"})
    _check(simulate(load_model(), scen, duration=2.0), PLACEMENT)


def test_golden_trajectory_of_the_load_balance_gait():
    scen = load_scenario("flat-1.0", {"params": str(LOAD_BALANCE_PARAMS)})
    assert scen.reflex_variant == "gh2010_load_balance"
    _check(simulate(load_model(), scen, duration=2.0), LOAD_BALANCE)


@pytest.mark.parametrize("mode", ["fast", "paper"])
def test_golden_trajectory(mode):
    ref = GOLDEN[mode]
    r = simulate(load_model(), load_scenario("paper-flat-1.0"), duration=2.0, mode=mode)
    assert r.data.shape[0] == 400
    # values first: a failure then says how far off the run is, not only that the hash moved
    for k, v in ref["sums"].items():
        assert r.objective_sums[k] == v, (k, r.objective_sums[k], v)
    assert r.summary["distance_m"] == ref["distance_m"]
    assert trajectory_hash(list(r.columns), r.data) == ref["sha256"]
