"""The whole forward dynamics against OpenSim 4.6: a 0.2 s replay of an exogait run.

exogait (paper mode at 0.05 ms, fine enough that its own step error is ~1e-4 deg) walks the
first 0.2 s of the paper's flat-1.0 gait (scenario ``paper-flat-1.0``: the paper's laws and
parameters, no delays; an input that no gait search changes) on its reflex controller; the
exported model then runs in OpenSim from exogait's exact initial state (coordinates, speeds,
fibre lengths, activations) with exogait's excitations, each held over its 5 ms control step
(:mod:`exogait.interop.opensim_replay`), integrated by CPodes at accuracy 1e-8. Skeleton,
muscle paths, Millard muscles, activation dynamics, contact, knee limits and the exoskeleton
interaction all enter; the joint angles must agree within 0.005 deg over the whole interval
(measured: 0.0017 deg max at 0.2 s, 3e-4 deg with accuracy 1e-10 and a 0.01 ms exogait step;
the bound was 0.01 deg until the seventeenth session). About 5 s per case.

A second case replays a gait that rests its stance knee on the -5 deg knee limit: the
load-scaled trunk balance gait pinned in ``tests/data/golden-flat-1.0-load.params`` (shipped
from the eleventh to the fourteenth session; also a fixed input). Until the seventeenth session
exogait's knee limit blended its spring in quadratically, 0.01 N m short of OpenSim's
CoordinateLimitForce beyond the 0.01 deg band, and the replays of such gaits differed by up to
0.011 deg (this one 0.0064); with the reference model's smooth step (D8) it agrees to 0.0025
deg, and the shipped flat gaits to 0.0017-0.0022 (docs/performance.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

osim = pytest.importorskip("opensim")

from exogait.interop.opensim_replay import record_run, replay  # noqa: E402
from exogait.model.loader import N_DOF, load_model  # noqa: E402
from exogait.scenario import load_scenario  # noqa: E402

DURATION = 0.2
LOAD_BALANCE_PARAMS = Path(__file__).parent / "data" / "golden-flat-1.0-load.params"
CASES = {
    "paper-flat-1.0": ("paper-flat-1.0", {}),
    "knee-on-limit": ("flat-1.0", {"params": str(LOAD_BALANCE_PARAMS),
                                   "controller.variant": "gh2010_load_balance"}),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_replay_in_opensim_matches_fine_step_run(exported_osim, case):
    osim.Logger.setLevelString("error")
    model = load_model()
    name, overrides = CASES[case]
    ys, us, cs, dt, _ = record_run(model, load_scenario(name, overrides), "paper", 100,
                                  DURATION)
    if case == "knee-on-limit":  # the right knee is past the -5 deg limit in stance
        assert np.degrees(ys[:, 4]).max() > -4.9
    ref = replay(exported_osim, model, ys[0], us, dt, cs, integrator="CPodes", accuracy=1e-8)
    assert ref.shape == ys.shape
    assert np.array_equal(ref[0, :N_DOF], ys[0, :N_DOF])  # the same initial state
    ang = np.degrees(np.abs(ref[:, 2:N_DOF] - ys[:, 2:N_DOF]))  # upper body and joints
    assert ang.max() < 0.005, (ang.max(), np.unravel_index(ang.argmax(), ang.shape))
    pos = np.abs(ref[:, :2] - ys[:, :2])  # upper-body x, y within 0.01 mm
    assert pos.max() < 1e-5, pos.max()
