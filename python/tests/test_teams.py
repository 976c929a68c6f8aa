"""Teams from Python: every target's and shepherd's arrays, a one-shepherd law driving each
shepherd, a team law with the whole team's arrays (its shape checked), a registered team law
in a sweep, the environment with two shepherds, and the team keys' bad input."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import shepherd
import shepherd.gym  # noqa: F401

TEAM = {
    "scenario.n_shepherds": 2,
    "scenario.n_targets": 2,
    "scenario.goals": [[-0.35, 0.0], [0.35, 0.0]],
    "run.t_max": 5.0,
}


def test_a_teams_run_has_every_target_and_shepherd():
    run = shepherd.load(set=TEAM).run()
    s = len(run.t)
    assert run.targets.shape == (s, 2, 2) and run.shepherds.shape == (s, 2, 2)
    np.testing.assert_array_equal(run.target, run.targets[:, 0])
    np.testing.assert_array_equal(run.shepherd, run.shepherds[:, 0])
    np.testing.assert_array_equal(run.targets[:, 1], run.sheep[:, 1])
    assert run.summary["n_shepherds"] == 2 and len(run.summary["shepherds_final"]) == 2
    assert len(run.summary["target_reached_times"]) == 2
    one = shepherd.load(set={"run.t_max": 5.0}).run()
    assert one.targets.shape[1:] == (1, 2) and "n_shepherds" not in one.summary


def behind(x_T, y, w_T, xdot_T):
    return 2.0 * (np.asarray(x_T) * 1.2 - y)


def test_a_one_shepherd_law_drives_each_shepherd_as_a_team_law_would():
    exp = shepherd.load(set=TEAM)
    each = exp.run(controller=behind)
    # The same formula over the whole team at once (goals: each target's own; the team law
    # gets the field's coordinates, so the goal is subtracted and added back).
    goals = np.array(TEAM["scenario.goals"])

    def team(x_T, y, w_T, xdot_T):
        return 2.0 * ((x_T - goals) * 1.2 - (y - goals))

    whole = exp.run(controller=shepherd.Controller(team, name="team", team=True))
    np.testing.assert_allclose(whole.sheep, each.sheep, rtol=0, atol=1e-12)
    np.testing.assert_allclose(whole.shepherds, each.shepherds, rtol=0, atol=1e-12)


def test_a_team_law_of_the_wrong_shape_is_a_config_error():
    exp = shepherd.load(set=TEAM)
    bad = shepherd.Controller(lambda *a: np.zeros(3), name="flat", team=True)
    with pytest.raises(shepherd.ConfigError, match=r"returned an array of shape \(3,\); a team law returns one velocity per shepherd, shape \(2, 2\)"):
        exp.run(controller=bad)
    with pytest.raises(shepherd.ConfigError, match=r"returned 3 numbers; it must return \(ux, uy\), shape \(2,\)"):
        shepherd.load().run(controller=lambda *a: (1.0, 2.0, 3.0))


def push_team(x_T, y, w_T, xdot_T):
    return 2.0 * (x_T * 1.2 - y)


shepherd.register_controller("push_team", law=push_team, team=True)


def test_a_registered_team_law_runs_in_a_sweep(in_tmp):
    sw = shepherd.sweep(
        set={
            **{k: v for k, v in TEAM.items() if k != "run.t_max"},
            "sweep.controllers": ["push_team", "farthest_assigned"],
            "sweep.n_sheep": [6],
            "sweep.seeds": [1, 2],
            "run.t_max": 3.0,
        },
        out=in_tmp / "sw",
        progress=False,
    )
    assert sorted(r["summary"]["controller"] for r in sw.runs) == [
        "farthest_assigned", "farthest_assigned", "push_team", "push_team"]
    assert all(r["summary"]["n_shepherds"] == 2 for r in sw.runs)


def test_the_environment_takes_a_team_as_one_agent():
    env = gymnasium.make("shepherd/Shepherding-v0", set=TEAM)
    assert env.action_space.shape == (2, 2)
    assert env.observation_space.shape == (2 + 2 + 10, 2)
    check_env(env.unwrapped)
    obs, info = env.reset(seed=1)
    obs, r, term, trunc, info = env.step(np.zeros((2, 2), dtype=np.float32))
    assert obs.shape == (14, 2) and not term
    paper = gymnasium.make("shepherd/Shepherding-v0", obs="paper", set=TEAM)
    assert paper.observation_space.shape == (8, 2)
    check_env(paper.unwrapped)
    vec = gymnasium.make_vec("shepherd/Shepherding-v0", num_envs=3,
                             vectorization_mode="vector_entry_point", set=TEAM)
    obs, _ = vec.reset(seed=2)
    assert obs.shape == (3, 14, 2) and vec.action_space.shape == (3, 2, 2)
    obs, r, term, trunc, _ = vec.step(np.zeros((3, 2, 2), dtype=np.float32))
    assert r.shape == (3,)
    # The baselines act for every shepherd.
    from shepherd.gym import policies

    act = policies.law(vec, "farthest_assigned")
    assert act(obs).shape == (3, 2, 2)
    vec.close()


@pytest.mark.parametrize(
    "sets, key",
    [
        ({"scenario.n_shepherds": 0}, "scenario.n_shepherds"),
        ({"scenario.n_targets": 0}, "scenario.n_targets"),
        ({"controller.law": "farthest", "scenario.n_targets": 2, "scenario.targets": [1, 1]}, "scenario.targets"),
        ({"controller.law": "farthest", "scenario.n_targets": 2, "scenario.goals": [[0.0, 0.0]]}, "scenario.goals"),
        ({"scenario.shepherd_starts": [[1.0, 1.0], [2.0, 2.0]]}, "scenario.shepherd_starts"),
        ({"scenario.n_shepherds": 2}, "scenario.n_shepherds"),
    ],
)
def test_a_team_keys_bad_value_is_a_config_error_naming_it(sets, key):
    with pytest.raises(shepherd.ConfigError) as e:
        shepherd.load(set=sets)
    assert e.value.key == key, str(e.value)
