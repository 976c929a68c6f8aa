"""Noise from Python (#53): a noisy experiment's summary names its noise and is a function of its
seeds; bad noise input is a ConfigError; the Gymnasium environment takes noise as a key and its
reset seed picks the Brownian path as it picks the placement."""

import numpy as np
import pytest

import shepherd
from conftest import without_wall

gymnasium = pytest.importorskip("gymnasium")
import shepherd.gym as sg  # noqa: E402

NOISY = {"model.noise": 0.3, "run.t_max": 1.0, "integrator.dt": 1e-3}


def test_a_noisy_run_names_its_noise_and_is_a_function_of_its_seeds():
    a = shepherd.load(set=NOISY).run(states=False).summary
    assert a["noise"] == {"sigma": 0.3, "sigma_shepherd": 0.0, "seed": 1, "resolution": 1e-5}
    assert a["integrator"] == "euler_maruyama" and a["shepherd_dynamics"] == "raw"
    b = shepherd.load(set=NOISY).run(states=False).summary
    assert without_wall(a) == without_wall(b)
    c = shepherd.load(set={**NOISY, "scenario.noise_seed": 2}).run(states=False).summary
    assert c["noise"]["seed"] == 2 and c["x_T_final"] != a["x_T_final"]
    # σ = 0 is the deterministic model: no noise in the summary.
    assert "noise" not in shepherd.load(set={**NOISY, "model.noise": 0.0}).run(states=False).summary


def test_bad_noise_is_a_config_error_naming_the_key():
    with pytest.raises(shepherd.ConfigError, match="model.noise"):
        shepherd.load(set={"model.noise": -1.0})
    with pytest.raises(shepherd.ConfigError, match="euler_maruyama"):
        shepherd.load(set={"model.noise": 0.3, "integrator.method": "dopri5"})


def _observation_after(seed, noise, steps=5):
    env = sg.ShepherdingEnv(set={**NOISY, "model.noise": noise})
    env.reset(seed=seed)
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(2, dtype=np.float32))
    return obs


def test_the_environment_takes_noise_and_its_reset_seed_picks_the_path():
    a = _observation_after(3, 0.3)
    assert np.array_equal(a, _observation_after(3, 0.3))
    assert not np.array_equal(a, _observation_after(3, 0.0))
