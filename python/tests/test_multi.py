"""shepherd.gym.multi: PettingZoo's Parallel API and seed tests in every observation mode, the
observations against the field, the rewards against the distances, the vector form against
parallel environments stepped one by one, the team laws acting through it, bad input."""

import warnings

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pettingzoo = pytest.importorskip("pettingzoo")

import shepherd  # noqa: E402
import shepherd.gym as sg  # noqa: E402
from shepherd.gym import multi, policies  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

MODES = [("paper", None), ("full", None), ("local", 4.0)]
SHORT = {"run.t_max": 2.0}


@pytest.mark.parametrize("obs,radius", MODES)
def test_pettingzoo_api_and_seed_tests_pass(obs, radius):
    env = multi.parallel_env(obs=obs, sensing_radius=radius)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=1000)
    # The one warning is ours: the API test passes a reset option the env does not know.
    assert [str(w.message) for w in caught] == [
        "reset options ['options'] are not used (known: positions, random_target_start, "
        "random_shepherd_start, settle)"]
    parallel_seed_test(lambda: multi.parallel_env(obs=obs, sensing_radius=radius))


def _step_all(env, u):
    return env.step({a: np.asarray(u[j], dtype=np.float32) for j, a in enumerate(env.agents)})


def test_paper_and_full_observations_are_the_field_seen_by_each_agent():
    st = {"scenario.n_sheep": 12, "scenario.n_shepherds": 3}
    full, paper = multi.parallel_env(set=st, obs="full"), multi.parallel_env(set=st, obs="paper")
    of, _ = full.reset(seed=4)
    op, _ = paper.reset(seed=4)
    rng = np.random.default_rng(1)
    for _ in range(10):
        u = rng.uniform(-5, 5, (3, 2))
        of, *_ = _step_all(full, u)
        op, *_ = _step_all(paper, u)
    field = full.state()
    assert field.shape == full.state_space.shape == (1 + 3 + 12, 2)
    assert np.array_equal(field, paper.state())
    target, ys = field[0], field[1:4]
    assert np.array_equal(field[4], target)  # the target is sheep 0, among the sheep rows
    for j, a in enumerate(full.possible_agents):
        assert np.array_equal(of[a][0], ys[j]) and np.array_equal(of[a][1:], field)
        o = op[a]
        assert o.shape == paper.observation_space(a).shape == (4 + 2, 2)
        # x_T and y in the frame of the goal (the origin here), then the other shepherds.
        assert np.array_equal(o[0], target) and np.array_equal(o[1], ys[j])
        assert np.array_equal(o[4:], np.delete(ys, j, axis=0))
    # w_T differs per agent: it counts the other shepherds' pushes, not the agent's own.
    assert not np.array_equal(op["shepherd_0"][2], op["shepherd_1"][2])
    assert np.array_equal(op["shepherd_0"][3], op["shepherd_1"][3])  # ẋ_T is one


def test_local_observations_are_what_is_within_the_sensing_radius_nearest_first():
    r, n, m = 6.0, 15, 3
    env = multi.parallel_env(set={"scenario.n_sheep": n, "scenario.n_shepherds": m}, obs="local",
                             sensing_radius=r)
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(3)
    seen_any = 0
    for _ in range(40):
        if not env.agents:
            break
        # Towards the target, with some noise: the agents come into sensing range.
        before = env.state().astype(np.float64)
        obs, *_ = _step_all(env, before[0] - before[1:1 + m] + rng.uniform(-4, 4, (m, 2)))
        field = env.state().astype(np.float64)
        ys, sheep = field[1:1 + m], field[1 + m:]
        for j, a in enumerate(env.possible_agents):
            o = obs[a]
            assert o.shape == (4 + n + m, 2)
            y = ys[j]
            off = sheep - y
            d = np.hypot(off[:, 0], off[:, 1])
            near = np.argsort(d, kind="stable")
            near = near[d[near] <= r]
            others = np.delete(ys, j, axis=0) - y
            do = np.hypot(others[:, 0], others[:, 1])
            near_o = np.argsort(do, kind="stable")
            near_o = near_o[do[near_o] <= r]
            assert np.array_equal(o[0], y.astype(np.float32))
            assert np.array_equal(o[1], [0, 0])  # the goal
            assert tuple(o[2]) == (len(near), len(near_o))
            assert tuple(o[3]) == (float(d[0] <= r), 0.0)
            assert np.allclose(o[4], off[0] if d[0] <= r else 0, atol=1e-5)
            assert np.allclose(o[5:5 + len(near)], off[near], atol=1e-5)
            assert not o[5 + len(near):5 + n].any()
            assert np.allclose(o[5 + n:5 + n + len(near_o)], others[near_o], atol=1e-5)
            assert not o[5 + n + len(near_o):].any()
            seen_any += 0 < len(near) < n
    assert seen_any > 0  # some agent saw some of the sheep, not all


def test_one_shepherd_is_the_single_environments_episode():
    single = sg.ShepherdingEnv(obs="paper")
    one = multi.parallel_env(experiment=shepherd.load(), obs="paper")
    assert one.possible_agents == ["shepherd_0"]
    o1, _ = single.reset(seed=5)
    o2, _ = one.reset(seed=5)
    assert np.array_equal(o1, o2["shepherd_0"])
    act = policies.lyapunov(single)
    while True:
        a = act(o1)
        o1, r1, t1, tr1, i1 = single.step(a)
        o2, r2, t2, tr2, i2 = one.step({"shepherd_0": a})
        assert np.array_equal(o1, o2["shepherd_0"])
        assert r1 == r2["shepherd_0"]
        assert (t1, tr1) == (t2["shepherd_0"], tr2["shepherd_0"])
        if t1 or tr1:
            break
    wall = {"wall_s"}
    s1, s2 = i1["summary"], i2["shepherd_0"]["summary"]
    assert {k: v for k, v in s1.items() if k not in wall} == {k: v for k, v in s2.items() if k not in wall}
    assert one.agents == []


def test_team_and_own_rewards_are_the_progress_of_the_targets():
    st = {**SHORT, "scenario.n_shepherds": 2, "scenario.n_targets": 2, "controller.law": "lyapunov"}
    team = multi.parallel_env(set=st, reward="team")
    own = multi.parallel_env(set=st, reward="own")
    _, i0 = team.reset(seed=1)
    own.reset(seed=1)
    d0 = np.array(i0["shepherd_0"]["target_distances"])
    totals_team, totals_own = np.zeros(2), np.zeros(2)
    rng = np.random.default_rng(0)
    while team.agents:
        u = rng.uniform(-3, 3, (2, 2))
        _, rt, *_, info = _step_all(team, u)
        _, ro, *_ = _step_all(own, u)
        totals_team += [rt[a] for a in team.possible_agents]
        totals_own += [ro[a] for a in own.possible_agents]
    d1 = np.array(info["shepherd_0"]["target_distances"])
    assert info["shepherd_0"]["stop_reason"] == "t_max"
    # Progress telescopes: the team shares the sum, each agent owns its target's.
    assert totals_team == pytest.approx(np.full(2, (d0 - d1).sum()))
    assert totals_own == pytest.approx(d0 - d1)
    assert [info[a]["target"] for a in team.possible_agents] == [0, 1]


def test_the_team_reward_without_a_stop_is_the_full_formula_to_the_bit():
    rng = np.random.default_rng(4)
    before = {"target_distances": np.r_[rng.uniform(0, 9, 14), 0.0, -0.0].reshape(8, 2)}
    after = {"target_distances": np.r_[rng.uniform(0, 9, 14), 0.0, 0.0].reshape(8, 2)}
    stops = np.full(8, "", dtype=object)
    for scope in ("team", "own"):
        r = multi.TeamReward(scope)
        fast = r(before, {**after, "stop_reason": stops, "n_stopped": 0}, [1, 0])
        full = r(before, {**after, "stop_reason": stops}, [1, 0])
        assert fast.shape == (8, 2) and fast.tobytes() == full.tobytes()


def test_a_reward_fn_returns_a_dict():
    def fn(before, after, actions):
        return {a: after["t"] + float(np.sum(u)) for a, u in actions.items()}
    env = multi.parallel_env(set=SHORT, reward_fn=fn, v_max=1.0)
    env.reset(seed=1)
    _, r, *_, info = _step_all(env, [[2.0, 2.0], [0.5, 0.0]])
    assert r == {"shepherd_0": pytest.approx(0.05 + 2.0), "shepherd_1": pytest.approx(0.05 + 0.5)}
    assert info["shepherd_0"]["clipped"] and not info["shepherd_1"]["clipped"]


@pytest.mark.parametrize("obs,radius", [("paper", None), ("local", 5.0)])
def test_the_vector_env_equals_parallel_envs_stepped_one_by_one_through_autoresets(obs, radius):
    n, st = 3, {"scenario.n_sheep": 10, "run.t_max": 1.0}
    vec = multi.ShepherdingParallelVectorEnv(n, set=st, obs=obs, sensing_radius=radius, threads=2)
    envs = [multi.parallel_env(set=st, obs=obs, sensing_radius=radius) for _ in range(n)]
    ov, _ = vec.reset(seed=10)
    for i, e in enumerate(envs):
        o, _ = e.reset(seed=10 + i)
        assert np.array_equal(ov[i], np.stack([o[a] for a in e.possible_agents]))
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(70):
        a = rng.uniform(-3, 3, (n, 2, 2)).astype(np.float32)
        ov, rv, tv, trv, iv = vec.step(a)
        assert ov.shape == vec.observation_space.shape and rv.shape == (n, 2)
        for i, e in enumerate(envs):
            if not e.agents:
                o, _ = e.reset()
                resets += 1
                assert not tv[i].any() and not trv[i].any() and not rv[i].any()
            else:
                o, r, t, tr, info = e.step({x: a[i, j] for j, x in enumerate(e.possible_agents)})
                assert list(rv[i]) == [r[x] for x in e.possible_agents]
                assert list(tv[i]) == [t[x] for x in e.possible_agents]
                assert list(trv[i]) == [tr[x] for x in e.possible_agents]
                # Every agent's info (built in Rust for the one episode) is what the vector
                # env's infos say of this slot, key for key.
                for j, x in enumerate(e.possible_agents):
                    got = info[x]
                    for key in ("t", "target_distance", "pair_distance", "min_pair_distance", "V"):
                        assert type(got[key]) is float and got[key] == iv[key][i], (key, i)
                    assert got["target_distances"] == list(iv["target_distances"][i])
                    assert got["clipped"] == iv["clipped"][i, j] and got["target"] == iv["target"][j]
                    assert got.get("stop_reason", "") == iv["stop_reason"][i]
                    assert ("summary" in got) == bool(iv.get("_summary", np.zeros(n, bool))[i])
            assert np.array_equal(ov[i], np.stack([o[x] for x in e.possible_agents]))
    assert resets >= n  # every slot went through at least one autoreset
    assert np.array_equal(vec.state()[0], envs[0].state())
    vec.close()


def test_a_team_law_through_the_env_is_its_sampled_run():
    # policies.farthest acting every period is the run of farthest with that sample period
    # (tests/episode.rs: to the bit, when the commands are not rounded to float32).
    st = {"scenario.n_sheep": 10, "scenario.n_shepherds": 2, "controller.law": "farthest"}
    env = multi.parallel_env(set=st)
    env.reset(seed=3)
    act = policies.farthest(env)
    while env.agents:
        *_, info = env.step(act())
    got = info["shepherd_0"]["summary"]
    want = env.experiment.with_set({"scenario.seed": 3, "controller.sample_period": 0.05}).run().summary
    assert got["integrator"] == want["integrator"] == "rkc"  # the default team's auto choice
    assert got["method_choice"] == want["method_choice"] == "auto: rkc (stiff: m_a·N = 100 ≥ 20)"
    assert got["stop_reason"] == want["stop_reason"] == "target_reached"
    # Equal but for the float32 rounding of the commands (the action space's dtype): within a
    # step or two of 13 000, the same arrival to ~1e-7.
    assert abs(got["steps_accepted"] - want["steps_accepted"]) <= 2
    assert got["t_end"] == pytest.approx(want["t_end"], rel=1e-6)


@pytest.mark.parametrize("name", ["lyapunov", "farthest", "farthest_assigned", "arc", "farthest_sectors"])
def test_the_team_baselines_act_in_both_forms(name):
    st = {**SHORT, "scenario.n_shepherds": 2, "scenario.n_targets": 2, "controller.law": "lyapunov",
          "scenario.n_sheep": 8}
    env = multi.parallel_env(set=st)
    vec = multi.ShepherdingParallelVectorEnv(2, set=st)
    env.reset(seed=7)
    vec.reset(seed=7)
    pe, pv = getattr(policies, name)(env), getattr(policies, name)(vec)
    a, av = pe(), pv()
    assert set(a) == {"shepherd_0", "shepherd_1"} and av.shape == (2, 2, 2)
    assert np.array_equal(np.stack([a["shepherd_0"], a["shepherd_1"]]), av[0])
    while env.agents:
        *_, info = env.step(pe())
    assert info["shepherd_0"]["stop_reason"] in ("t_max", "target_reached", "collision")


def test_rendering_draws_every_shepherd_and_rerun_records(tmp_path):
    env = multi.parallel_env(set={"scenario.n_shepherds": 3}, render_mode="rgb_array")
    env.reset(seed=1)
    for _ in range(5):
        _step_all(env, np.zeros((3, 2)))
    img = env.render()
    assert img.shape == (480, 480, 3) and img.dtype == np.uint8
    rec = multi.parallel_env(set=SHORT, render_mode="rerun", out=tmp_path)
    rec.reset(seed=1)
    while rec.agents:
        _step_all(rec, np.ones((2, 2)))
    rec.close()
    assert sorted(p.rsplit(".", 1)[1] for p in rec.recordings) == ["mcap", "rrd"]


def test_bad_input_is_a_value_error_naming_it():
    with pytest.raises(ValueError, match="obs"):
        multi.parallel_env(obs="nope")
    with pytest.raises(ValueError, match="reward"):
        multi.parallel_env(reward="nope")
    with pytest.raises(ValueError, match="sensing_radius"):
        multi.parallel_env(obs="local", sensing_radius=0.0)
    with pytest.raises(ValueError, match="sensing_radius"):
        multi.parallel_env(obs="local", sensing_radius=float("nan"))
    with pytest.raises(ValueError, match="sensing_radius"):
        multi.parallel_env(obs="paper", sensing_radius=2.0)
    with pytest.raises(ValueError, match="sensing_radius"):
        multi.parallel_env(obs="local")
    with pytest.raises(ValueError, match="local"):
        sg.ShepherdingEnv(obs="local")
    env = multi.parallel_env()
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    with pytest.raises(RuntimeError, match="call reset"):
        policies.farthest(env)()
    env.reset(seed=1)
    with pytest.raises(ValueError, match="shepherd_1"):
        env.step({"shepherd_0": np.zeros(2)})
    with pytest.raises(ValueError, match="shape"):
        env.step({"shepherd_0": np.zeros(3), "shepherd_1": np.zeros(2)})
    with pytest.raises(ValueError, match="shepherd_7"):
        env.step({"shepherd_0": np.zeros(2), "shepherd_1": np.zeros(2), "shepherd_7": np.zeros(2)})
    with pytest.raises(ValueError, match="not finite"):
        env.step({"shepherd_0": np.full(2, np.nan), "shepherd_1": np.zeros(2)})
    with pytest.raises(ValueError, match="agent"):
        env.observation_space("shepherd_9")
    vec = multi.ShepherdingParallelVectorEnv(2)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        vec.step(np.zeros((2, 2)))


def test_the_team_training_example_runs_and_scores_against_both_baselines(tmp_path):
    import pathlib
    import subprocess
    import sys

    root = pathlib.Path(__file__).resolve().parents[2]
    png = tmp_path / "curve.png"
    p = subprocess.run(
        [sys.executable, str(root / "examples" / "python" / "train_team.py"), "--iterations", "2",
         "--population", "4", "--train-seeds", "1", "--test-seeds", "2", "--t-max", "3",
         "--plot", str(png)],
        capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "iteration  2:" in p.stdout
    for name in ("learnt", "farthest", "farthest_assigned"):
        assert name in p.stdout
    assert png.stat().st_size > 10_000


def test_reset_options_place_the_agents_by_the_seed_and_settle_the_swarm():
    env = multi.parallel_env(set={"scenario.n_shepherds": 2}, obs="full")
    env.reset(seed=1)
    fixed = env.state()[:3].copy()  # the target, then the two shepherds
    opts = {"random_target_start": True, "random_shepherd_start": True, "settle": 0.2}
    env.reset(seed=1, options=opts)
    moved = env.state().copy()
    assert not np.array_equal(moved[0], fixed[0]) and not np.array_equal(moved[1:3], fixed[1:3])
    # As the experiment with those keys starts (the placement of that seed, settled), and the
    # options hold for the later episodes.
    keys = {"scenario.n_shepherds": 2, "scenario.random_target_start": True,
            "scenario.random_shepherd_start": True, "scenario.settle": 0.2}
    same = multi.parallel_env(set=keys, obs="full")
    same.reset(seed=1)
    assert np.array_equal(same.state(), moved)
    env.reset(seed=1)
    assert np.array_equal(env.state(), moved)
    with pytest.raises(ValueError, match="n_sheep"):
        env.reset(options={"n_sheep": 20})
    with pytest.raises(shepherd.ConfigError, match="scenario.settle"):
        env.reset(options={"settle": -1.0})
