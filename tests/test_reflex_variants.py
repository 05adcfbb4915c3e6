"""Reflex-law variants: the paper's laws and the Geyer & Herr (2010) / SCONE GH2010 form."""

from __future__ import annotations

import numpy as np
import pytest

import exogait
from exogait.control import reflex as rf
from exogait.control.phases import EARLY_STANCE, EARLY_SWING, LANDING, LIFTOFF
from exogait.errors import ExogaitError


def one_row(**values):
    s = np.zeros(rf.N_SENSORS)
    for k, v in values.items():
        s[rf.SENSOR_NAMES.index(k)] = v
    return s[None, :].copy()


def excite(w, phases, hist, variant, ref=-0.105):
    out = np.zeros(rf.N_EXCITATIONS)
    rf.excitations(w, np.array(phases, dtype=np.int64), hist, 0, np.zeros(3, dtype=np.int64),
                   out, variant, ref)
    return out


W0 = rf.params_to_array(rf.INITIAL_PARAMS)
ILI_R = rf.ILI


def test_swing_ili_length_terms_clipped_on_their_own():
    # swing, HAM shorter than its offset: the paper's law lets -K_L2 (l_HAM - l0) excite ILI
    hist = one_row(**{"r.l_ILI": 0.5, "r.l_HAM": 0.5, "q_UB": -0.105})
    paper = excite(W0, [EARLY_SWING, EARLY_STANCE], hist, rf.VARIANT_PAPER)[ILI_R]
    gh = excite(W0, [EARLY_SWING, EARLY_STANCE], hist, rf.VARIANT_GH2010)[ILI_R]
    k_l2, l0_ham = rf.INITIAL_PARAMS["K_L2_ILI"], rf.INITIAL_PARAMS["l0_HAM"]
    assert paper == pytest.approx(min(1.0, -k_l2 * (0.5 - l0_ham) + 0.35 * (0.5 - 0.6)))
    assert gh == 0.0  # both length terms clipped to zero, trunk at its reference


def test_stance_trunk_reference_is_fixed_in_gh2010():
    w = W0.copy()
    w[rf.Param.Q0_UB] = -0.3  # an optimiser moved q0_UB: the paper's stance laws follow it
    hist = one_row(**{"q_UB": -0.105})
    paper = excite(w, [EARLY_STANCE, EARLY_SWING], hist, rf.VARIANT_PAPER)
    gh = excite(w, [EARLY_STANCE, EARLY_SWING], hist, rf.VARIANT_GH2010)
    # at the GH2010 reference the stance HAM/GLU get only their constant
    assert gh[rf.HAM] == pytest.approx(rf.INITIAL_PARAMS["C_HAM"])
    assert paper[rf.HAM] == max(0.0, rf.INITIAL_PARAMS["C_HAM"] - 1.91 * (-0.105 + 0.3)) == 0.0


def test_paper_variant_is_the_default_and_unchanged():
    hist = one_row(**{"r.l_ILI": 0.9, "r.l_HAM": 0.95, "q_UB": -0.2, "dq_UB": 0.1})
    out = np.zeros(rf.N_EXCITATIONS)
    rf.excitations(W0, np.array([EARLY_SWING, EARLY_STANCE]), hist, 0,
                   np.zeros(3, dtype=np.int64), out)
    assert np.array_equal(out, excite(W0, [EARLY_SWING, EARLY_STANCE], hist, 0))


def test_scenario_option(tmp_path):
    s = exogait.load_scenario("flat-1.0", **{"controller.variant": "gh2010"})
    assert s.reflex_variant == "gh2010" and s.stance_trunk_reference == -0.105
    with pytest.raises(ExogaitError, match="controller.variant"):
        exogait.load_scenario("flat-1.0", **{"controller.variant": "gh2011"})
    r = exogait.simulate(exogait.load_model(), s, duration=0.5)
    assert r.summary["stop_reason"] == "completed"


def test_gh2010_swing_ham_feeds_back_its_own_force():
    # early swing and landing: HAM = {K_F_HAM F_HAM}_+ (the paper: 0, then C_HAM + K_F F_GLU)
    hist = one_row(**{"r.F_HAM": 0.4, "r.F_GLU": 0.1, "r.l_ILI": 0.7, "r.l_HAM": 0.9,
                      "q_UB": -0.12, "dq_UB": 0.2})
    k_f, c = rf.INITIAL_PARAMS["K_F_HAM"], rf.INITIAL_PARAMS["C_HAM"]
    for phase, paper_ham in ((EARLY_SWING, 0.0), (LANDING, c + k_f * 0.1)):
        paper = excite(W0, [phase, EARLY_STANCE], hist, rf.VARIANT_PAPER)
        gh = excite(W0, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010)
        sw = excite(W0, [phase, EARLY_STANCE], hist, rf.VARIANT_GH2010_SWING)
        assert paper[rf.HAM] == pytest.approx(paper_ham) and gh[rf.HAM] == paper[rf.HAM]
        assert sw[rf.HAM] == pytest.approx(k_f * 0.4)
        # every other muscle, and the stance leg, as in gh2010
        others = [i for i in range(rf.N_EXCITATIONS) if i != rf.HAM]
        assert np.array_equal(sw[others], gh[others])
    # stance and liftoff HAM unchanged
    for phase in (EARLY_STANCE, LIFTOFF):
        assert np.array_equal(excite(W0, [phase, EARLY_SWING], hist, rf.VARIANT_GH2010_SWING),
                              excite(W0, [phase, EARLY_SWING], hist, rf.VARIANT_GH2010))
