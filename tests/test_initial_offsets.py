"""The initial posture's offsets (docs/decisions.md D71; SCONE's ``initial_state_offset``)."""

from __future__ import annotations

import numpy as np
import pytest

import exogait
from exogait.control import reflex as rf
from exogait.dynamics.system import IQ, IV, NY, forces, make_params, make_work
from exogait.errors import ExogaitError
from exogait.model.loader import COORDINATES
from exogait.simulation import Simulation, initial_state_vector

#: an offset of each coordinate SCONE offsets, in rad (distinct, both signs)
OFFSETS = dict(zip(rf.INITIAL_OFFSET_COORDINATES,
                   (0.02, -0.03, 0.05, -0.04, 0.01, -0.06, 0.03), strict=True))


@pytest.fixture(scope="module")
def model():
    return exogait.load_model()


def _with_offsets(w: np.ndarray) -> np.ndarray:
    w = rf.complete_params(w)
    for c, x in OFFSETS.items():
        w[rf.PARAM_NAMES.index(f"offset_{c}")] = x
    return w


@pytest.mark.parametrize("slope_percent", [0.0, 3.0])
def test_each_offset_moves_its_coordinate_and_the_feet_still_carry_the_body(model,
                                                                             slope_percent):
    scen = exogait.load_scenario("flat-1.0", {"slope_percent": slope_percent})
    w, _ = exogait.load_params(None, scen)
    y0 = initial_state_vector(model, scen, w)
    y1 = initial_state_vector(model, scen, _with_offsets(w))
    assert y1.shape == (NY,)
    q0, q1 = y0[IQ:IV], y1[IQ:IV]
    for i, name in enumerate(COORDINATES):
        side = name.split("_")[0]
        key = f"{side}_hip" if name.endswith("_exo") else name
        if key in OFFSETS:
            assert q1[i] - q0[i] == pytest.approx(OFFSETS[key], abs=1e-12), name
        elif name != "y_UB":  # the height is set again by the initial load
            assert q1[i] == q0[i], name
    # the exoskeleton thighs start aligned with their hips, velocities are the reference's
    for side in ("r", "l"):
        assert q1[COORDINATES.index(f"{side}_exo")] == q1[COORDINATES.index(f"{side}_hip")]
    assert np.array_equal(y1[IV:IV + len(COORDINATES)], y0[IV:IV + len(COORDINATES)])
    # the height is found again for the new posture: the spheres' elastic forces (k d^1.5,
    # the static part of the contact) carry one body weight
    P, W = make_params(model), make_work(model)
    forces(P, W, y1.copy(), np.zeros(2), scen.slope)
    depth = np.maximum(W.grf[:, 5], 0.0)
    elastic = float(np.sum(float(model.contact[0]) * depth ** 1.5))
    assert elastic == pytest.approx(model.total_mass * model.gravity, rel=1e-6)
    assert y1[IQ + COORDINATES.index("y_UB")] != y0[IQ + COORDINATES.index("y_UB")]


def test_zero_offsets_are_the_fixed_initial_state(model):
    scen = exogait.load_scenario("flat-1.0")
    w, _ = exogait.load_params(None, scen)
    short = w[:rf.COMPLETABLE_LENGTHS[-2]]  # a parameter file from before the offsets
    assert np.array_equal(initial_state_vector(model, scen, short),
                          initial_state_vector(model, scen, w))
    a = Simulation(model, scen, short)
    b = Simulation(model, scen, _with_offsets(w))
    a.step(200)
    b.step(200)
    assert not np.array_equal(a.data.y, b.data.y)


def test_the_scenario_key_is_a_bool():
    assert not exogait.load_scenario("flat-1.0").search_initial_offsets
    on = exogait.load_scenario("flat-1.0", {"search_initial_offsets": True})
    assert on.search_initial_offsets
    with pytest.raises(ExogaitError, match=r"flat-1.0.toml: search_initial_offsets: expected "
                                           r"true or false, got 'yes'"):
        exogait.load_scenario("flat-1.0", {"search_initial_offsets": "yes"})


def test_offsets_are_written_to_a_parameter_file_only_when_set(tmp_path):
    from exogait.io.params import format_params, read_params

    w = rf.complete_params(np.array([r[2] for r in rf.ALL_PARAMETERS]))
    assert "offset_" not in format_params(rf.array_to_params(w))
    text = format_params(rf.array_to_params(_with_offsets(w)))
    (tmp_path / "a.params").write_text(text)
    back = read_params(tmp_path / "a.params")
    assert all(back[f"offset_{c}"] == x for c, x in OFFSETS.items())
