"""Golden trajectories guard the hot path, hashed bit for bit: a 2 s paper-flat-1.0 run (the
paper's laws, no delays), a 2 s run of the flat-1.0 gait shipped from the seventh to the tenth
session (Geyer & Herr's laws with foot placement, neural delays) and a 2 s run of the
flat-1.0 gait shipped from the eleventh to the fourteenth session (those laws with load-scaled
trunk balance); the two gaits' parameters are kept in ``tests/data``, so shipping a new gait
does not move a hash.

The hash covers the time series columns listed in ``tests/data/golden_columns.txt`` (the 153
columns of the first version, in that order, as float64 bytes), so adding output columns does
not change it, and the objective sums. Change the stored values only in a commit that explains
why the trajectory changed (see docs/performance.md, "golden trajectory"). Last moved in the
seventeenth session: the knee limit became OpenSim's CoordinateLimitForce exactly (D8).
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
        "sha256": "50a0b8ca3f9dbc00165a29f2ba139c161c22b84528c805ebc7d1ddefc627a1c1",
        "sums": {"steps": 400, "vel_sq_sum": 8.727742274819587, "ankle_excess_sum_rad": 0.0,
                 "grf_excess_sum_bw": 0.081977770997386,
                 "knee_limit_excess_sum_Nm": 80.10009280352517,
                 "metabolic_energy_J": 796.5383365140677,
                 "x_com_start_m": -0.08925173069961846, "x_com_end_m": 2.0454324526541026},
        "distance_m": 2.134684183353721,
    },
    "paper": {
        "sha256": "6f2a056aaaa8ebeb6eae07d0b76aa855ae033af102465942c1acf21fbff4bceb",
        "sums": {"steps": 400, "vel_sq_sum": 9.780807436015644, "ankle_excess_sum_rad": 0.0,
                 "grf_excess_sum_bw": 0.3516990470946421,
                 "knee_limit_excess_sum_Nm": 58.333735379040895,
                 "metabolic_energy_J": 787.5446245852746,
                 "x_com_start_m": -0.08925173069961846, "x_com_end_m": 1.9853213765385227},
        "distance_m": 2.074573107238141,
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
PLACEMENT = {"sha256": "1724c315affed2a50b4b7753fdfe2c5c4abf64581466a7dd5129b3d0c0f22902",
             "distance_m": 2.1317369570837, "metabolic_energy_J": 658.8844495359018}
PLACEMENT_PARAMS = Path(__file__).parent / "data" / "golden-flat-1.0-placement.params"

#: the flat-1.0 gait shipped from the eleventh to the fourteenth session
#: (gh2010_load_balance), default mode: pinned when it was shipped
LOAD_BALANCE = {"sha256": "1cb094e58e84774ca148e262c28a08d4ba0b49338db1de1cd8e920721f0cc2a3",
                "distance_m": 2.068779539503833, "metabolic_energy_J": 658.2324263390047}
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
