"""Seeded motor noise: the generator's statistics, the [noise] table, and its effect on a run."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from scipy import stats

import exogait
from exogait.core.noise import standard_normal
from exogait.core.step import step1
from exogait.errors import ExogaitError
from exogait.simulation import Simulation


@njit(cache=True)
def _draws(seed, n_steps, n_index):
    out = np.empty((n_steps, n_index))
    for s in range(n_steps):
        for k in range(n_index):
            out[s, k] = standard_normal(seed, s, k)
    return out


def test_generator_is_deterministic_and_standard_normal():
    x = _draws(7, 4000, 14)
    assert np.array_equal(x, _draws(7, 4000, 14))
    assert standard_normal(7, 123, 5) == x[123, 5]
    flat = x.ravel()
    se = 1.0 / np.sqrt(flat.size)
    assert abs(flat.mean()) < 4.0 * se
    assert flat.std() == pytest.approx(1.0, abs=4.0 * np.sqrt(2.0) * se)
    assert stats.kstest(flat, "norm").pvalue > 1e-4
    # independent across steps, muscles and seeds
    assert abs(np.corrcoef(x[:-1, 0], x[1:, 0])[0, 1]) < 4.0 / np.sqrt(x.shape[0])
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 4.0 / np.sqrt(x.shape[0])
    y = _draws(8, 4000, 14)
    assert abs(np.corrcoef(x.ravel(), y.ravel())[0, 1]) < 4.0 * se


def scenario(tmp_path, noise: str = ""):
    """The shipped flat-1.0 gait with its own reflex-law variant, and ``noise``."""
    variant = exogait.load_scenario("flat-1.0").reflex_variant
    p = tmp_path / "noisy.toml"
    p.write_text('target_speed = 1.0\nparams = "flat-1.0"\n[exoskeleton]\n'
                 'controller = "transparent"\n[controller]\ndelays = true\n'
                 f'variant = "{variant}"\n{noise}')
    return exogait.load_scenario(p)


def test_noise_table_parsed_and_validated(tmp_path):
    assert scenario(tmp_path).noise == (0.0, 0.0, 0)
    s = scenario(tmp_path, "[noise]\nexcitation_sd = 0.01\nexcitation_cv = 0.1\nseed = 5\n")
    assert s.noise == (0.01, 0.1, 5)
    for bad, match in [("excitation_sd = -0.1", "noise: excitation_sd: must be in"),
                       ("excitation_cv = 2.0", "noise: excitation_cv: must be in"),
                       ("seed = 1.5", "noise.seed: expected an integer"),
                       ("seed = -1", "noise.seed: expected an integer"),
                       ("sd = 0.1", "noise.sd: unknown key")]:
        with pytest.raises(ExogaitError, match=match):
            scenario(tmp_path, f"[noise]\n{bad}\n")


def test_initial_state_is_noise_free(tmp_path):
    from exogait.simulation import initial_state_vector

    model = exogait.load_model()
    clean, noisy = scenario(tmp_path), scenario(tmp_path, "[noise]\nexcitation_sd = 0.05\n")
    w, _ = exogait.load_params(None, clean)
    assert np.array_equal(initial_state_vector(model, clean, w),
                          initial_state_vector(model, noisy, w))


def test_motor_noise_draws_the_numbers_of_the_current_step(tmp_path):
    """``motor_noise`` at control step k adds ``(sd + cv u) n(seed, k, muscle)``, clipped."""
    from exogait.core.layout import Counter
    from exogait.core.step import motor_noise

    sim = Simulation(exogait.load_model(),
                     scenario(tmp_path, "[noise]\nexcitation_sd = 0.05\nexcitation_cv = 0.3\n"
                                        "seed = 9\n"))
    u = np.linspace(0.0, 1.0, sim.data.excitation.size)
    for k in (0, 1, 777):
        sim.data.excitation[:] = u
        sim.data.counters[Counter.STEP] = k
        motor_noise(sim.model, sim.data)
        n = np.array([standard_normal(9, k, mu) for mu in range(u.size)])
        np.testing.assert_allclose(sim.data.excitation, np.clip(u + (0.05 + 0.3 * u) * n, 0, 1),
                                   rtol=0, atol=1e-15)


def test_noisy_run_is_the_same_however_it_is_split(tmp_path):
    """One call, many calls, and a get_state/set_state restart give the same noisy run."""
    model = exogait.load_model()
    scen = scenario(tmp_path, "[noise]\nexcitation_sd = 0.01\nseed = 5\n")
    whole = Simulation(model, scen)
    whole.step(200)
    parts = Simulation(model, scen)
    for n in (1, 7, 42, 50):
        parts.step(n)
    saved = parts.get_state()
    parts.step(100)
    again = Simulation(model, scen)
    again.set_state(saved)
    again.step(100)
    for sim in (parts, again):
        assert np.array_equal(sim.data.y, whole.data.y)
        assert np.array_equal(sim.data.excitation, whole.data.excitation)


def test_first_step_excitations_carry_exactly_the_drawn_noise(tmp_path):
    """From the same (noise-free) initial state the reflexes give the same excitations ``u``;
    the noisy scenario's are ``clip(u + (sd + cv u) n)`` with ``n`` the generator's numbers of
    control step 0."""
    model = exogait.load_model()
    clean = Simulation(model, scenario(tmp_path))
    noisy = Simulation(model, scenario(tmp_path, "[noise]\nexcitation_sd = 0.05\n"
                                                 "excitation_cv = 0.2\nseed = 11\n"))
    for sim in (clean, noisy):
        step1(sim.model, sim.data)
    u = clean.data.excitation.copy()
    n = np.array([standard_normal(11, 0, k) for k in range(u.size)])
    expected = np.clip(u + (0.05 + 0.2 * u) * n, 0.0, 1.0)
    np.testing.assert_allclose(noisy.data.excitation, expected, rtol=0, atol=1e-15)
    assert not np.array_equal(noisy.data.excitation, u)


def test_runs_repeat_by_seed_and_zero_noise_is_none(tmp_path):
    model = exogait.load_model()

    def run(noise):
        r = exogait.simulate(model, scenario(tmp_path, noise), duration=1.0)
        return r.timeseries["r_SOL_activation"], r.timeseries["com_x_m"]

    base = run("")
    zero = run("[noise]\nexcitation_sd = 0.0\nseed = 3\n")
    a = run("[noise]\nexcitation_sd = 0.01\nseed = 3\n")
    b = run("[noise]\nexcitation_sd = 0.01\nseed = 3\n")
    c = run("[noise]\nexcitation_sd = 0.01\nseed = 4\n")
    for x, y in zip(base, zero, strict=True):
        assert np.array_equal(x, y)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    assert not np.array_equal(a[0], base[0])
