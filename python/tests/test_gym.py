"""shepherd.gym: the Gymnasium contract, determinism, the vector environment against single
ones, sampled-data convergence to the continuous run, rendering and recordings, bad input."""

import json
import pathlib
import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import shepherd  # noqa: E402
import shepherd.gym as sg  # noqa: E402
from shepherd.gym import policies  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

SHORT = {"run.t_max": 1.0}


@pytest.mark.parametrize("obs", ["full", "paper"])
def test_check_env_passes_for_both_observation_modes(obs):
    with warnings.catch_warnings():
        # Gymnasium's advice (a normalised action Box, finite observation bounds) is not an error.
        warnings.simplefilter("ignore", UserWarning)
        env = gymnasium.make("shepherd/Shepherding-v0", obs=obs, render_mode="rgb_array",
                             set=SHORT)
        check_env(env.unwrapped)
    shape = (12, 2) if obs == "full" else (4, 2)
    assert env.observation_space.shape == shape


def test_make_with_overrides_sets_the_swarm():
    env = gymnasium.make("shepherd/Shepherding-v0", set={"scenario.n_sheep": 50, "scenario.side": 30})
    obs, info = env.reset(seed=2)
    assert obs.shape == (52, 2) and obs.dtype == np.float32
    # Row 0 is the target, rows 2.. the sheep (the target at row 2 + T).
    assert np.array_equal(obs[0], obs[2 + env.unwrapped.experiment.config["scenario"]["target"]])


def _episode(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(obs)
        rewards.append(r)
        if term or trunc:
            break
    return np.array(out), np.array(rewards), info


def test_the_same_seed_gives_the_same_episode_bit_for_bit():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-5, 5, size=(200, 2)).astype(np.float32)
    a = _episode(sg.ShepherdingEnv(set=SHORT), 4, actions)
    b = _episode(sg.ShepherdingEnv(set=SHORT), 4, actions)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert a[2]["summary"] == {**b[2]["summary"], "wall_s": a[2]["summary"]["wall_s"]}
    c = _episode(sg.ShepherdingEnv(set=SHORT), 5, actions)
    assert not np.array_equal(a[0][0], c[0][0])


def test_reset_seed_is_the_placement_of_scenario_seed():
    env = sg.ShepherdingEnv(obs="full")
    obs, _ = env.reset(seed=7)
    run = shepherd.load(None, {"scenario.seed": 7, "run.t_max": 0.05}).run()
    assert np.array_equal(obs[2:], run.sheep[0].astype(np.float32))
    assert np.array_equal(obs[1], run.shepherd[0].astype(np.float32))


def _slot_info(d, i):
    """What one environment's info is, read off a batch answer's columns for slot i."""
    info = {"t": float(d["t"][i]), "target_distance": float(d["target_distance"][i]),
            "pair_distance": float(d["pair_distance"][i]),
            "min_pair_distance": float(d["min_pair_distance"][i]), "V": float(d["V"][i]),
            "events": list(d["events"][i])}
    if "clipped" in d:
        info["clipped"] = bool(d["clipped"][i])
    if d["stop_reason"][i]:
        info["stop_reason"] = d["stop_reason"][i]
    if d["summary"][i] is not None:
        info["summary"] = d["summary"][i]
    return info


def _same_info(got, want):
    """The same keys in the same order, the same values (a summary's wall time aside),
    Python floats."""
    if "summary" in want:
        for s in (got["summary"], want["summary"]):
            s.pop("wall_s")
    assert list(got) == list(want) and got == want
    assert all(type(got[key]) is float for key in ("t", "V", "target_distance"))


def test_the_vector_env_equals_single_envs_stepped_one_by_one_through_autoresets():
    n, steps = 3, 50  # t_max = 1 at T = 0.05: every episode truncates at step 20
    venv = sg.ShepherdingVectorEnv(n, set=SHORT, threads=2)
    assert venv.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    rng = np.random.default_rng(1)
    actions = rng.uniform(-8, 8, size=(steps, n, 2)).astype(np.float32)
    vobs, _ = venv.reset(seed=10)
    v_start = venv.unwrapped._b.last  # the batch answer of the reset
    v_obs, v_rew, v_done, v_ends, v_info = [vobs], [], [], [], []
    for k in range(steps):
        o, r, te, tr, info = venv.step(actions[k])
        v_obs.append(o)
        v_rew.append(r)
        v_done.append(te | tr)
        v_ends.append((te, tr))
        v_info.append(venv.unwrapped._b.last)  # the batch answer the infos come from
    venv.close()
    for i in range(n):
        env = sg.ShepherdingEnv(set=SHORT)
        o, info = env.reset(seed=10 + i)
        assert np.array_equal(o, v_obs[0][i])
        _same_info(info, _slot_info(v_start, i))  # a reset's info too is built in Rust
        done = False
        for k in range(steps):
            if done:  # next-step autoreset: the vector env resets, ignoring the action
                o, _ = env.reset()
                r, d = 0.0, False
            else:
                o, r, te, tr, info = env.step(actions[k][i])
                d = te or tr
                # The single env's info (built in Rust from the same step) is the one the batch
                # answer gives for this slot.
                assert (te, tr) == (v_ends[k][0][i], v_ends[k][1][i]), (i, k)
                _same_info(info, _slot_info(v_info[k], i))
            assert np.array_equal(o, v_obs[k + 1][i]), (i, k)
            assert r == v_rew[k][i] and d == v_done[k][i], (i, k)
            done = d
    assert sum(d.sum() for d in v_done) >= n * 2  # the autoresets were exercised


def test_a_law_answered_in_float32_is_the_float64_answer_rounded():
    # The policies ask Rust for float32 (the action spaces' dtype) instead of rounding in numpy.
    env = sg.ShepherdingVectorEnv(3, set={**SHORT, "scenario.n_sheep": 12}, threads=1)
    env.reset(seed=2)
    native = env.unwrapped._b.native
    for name in ("lyapunov_sampled", "farthest"):
        wide, narrow = native.law(name, {}), native.law(name, {}, True)
        assert narrow.dtype == np.float32 and narrow.shape == wide.shape == (3, 2)
        assert narrow.tobytes() == wide.astype(np.float32).tobytes()
    env.close()


def test_a_law_policy_computed_with_the_step_acts_as_one_asked_after_it():
    # Env a's Lyapunov policy is answered from what the step computed at its end (one
    # hand-off a step); env b asks for another law in between, so its Lyapunov law is
    # computed fresh each time it is asked. Through autoresets and a reset mid-way, both
    # act alike to the bit. A law registered from Python is called when asked, never ahead.
    n = 3
    a, b = (sg.ShepherdingVectorEnv(n, set=SHORT, threads=2) for _ in range(2))
    act_a, act_b, other = policies.lyapunov(a), policies.lyapunov(b), policies.farthest(b)
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    ends = 0
    for k in range(60):
        if k == 33:
            oa, _ = a.reset(seed=9)
            ob, _ = b.reset(seed=9)
        ua = act_a(oa)
        ub = act_b(ob)
        other(ob)
        assert np.array_equal(ua, ub), k
        oa, _, ta, tra, _ = a.step(ua)
        ob, *_ = b.step(ub)
        assert np.array_equal(oa, ob), k
        ends += int((ta | tra).sum())
    assert ends >= n  # the autoresets were exercised
    a.close()
    b.close()
    calls = []
    shepherd.register_controller("counted_policy", law=lambda x_T, y, w_T, xdot_T: (
        calls.append(1) or (0.0, 0.0)), replace=True)
    env = sg.ShepherdingVectorEnv(n, set=SHORT, threads=1)
    obs, _ = env.reset(seed=1)
    act = policies.law(env, "counted_policy")
    for _ in range(5):
        obs, *_ = env.step(act(obs))
    env.close()
    assert len(calls) == 5 * n


def test_a_vector_env_too_large_for_memory_is_an_error_not_an_abort():
    # 10**12 slots are more than an address space holds, with any overcommit policy; the
    # worker threads used to abort the interpreter failing to allocate them.
    with pytest.raises(RuntimeError, match="cannot hold 1000000000000 episodes: not enough memory"):
        sg.ShepherdingVectorEnv(num_envs=10**12)


def test_make_vec_uses_the_rust_vector_env():
    envs = gymnasium.make_vec("shepherd/Shepherding-v0", num_envs=4,
                              vectorization_mode="vector_entry_point", set=SHORT)
    assert isinstance(envs.unwrapped, sg.ShepherdingVectorEnv)
    obs, info = envs.reset(seed=0)
    assert obs.shape == (4, 12, 2)
    act = policies.farthest(envs)
    obs, r, te, tr, info = envs.step(act(obs))
    assert r.shape == (4,) and info["t"].tolist() == [0.05] * 4
    envs.close()


def _sampled_error(T, sampled, t_end, reference):
    env = sg.ShepherdingEnv(set={"run.t_max": t_end}, control_period=T, v_max=1e9, obs="paper")
    obs, _ = env.reset(seed=1)
    act = policies.lyapunov(env, sampled=sampled)
    while True:
        obs, _, term, trunc, info = env.step(act(obs))
        if term or trunc:
            break
    assert info["stop_reason"] == "t_max"
    return abs(info["summary"]["x_T_norm_final"] - reference)


@pytest.mark.parametrize("sampled", [True, False])
def test_the_lyapunov_law_through_the_env_approaches_the_continuous_run(sampled):
    t_end = 2.0
    cont = shepherd.load(None, {"run.t_max": t_end}).run().summary
    assert cont["shepherd_dynamics"] == "ideal_sliding"
    errs = [_sampled_error(T, sampled, t_end, cont["x_T_norm_final"]) for T in (1e-2, 1e-3, 1e-4)]
    assert errs[0] > errs[1] > errs[2], errs
    assert errs[2] < 2e-5 * cont["x_T_norm_final"], errs


def test_the_proposed_law_reaches_the_goal_through_the_env_and_the_reward_adds_up():
    env = sg.ShepherdingEnv()
    for act in (policies.lyapunov(env), policies.farthest(env)):
        obs, info = env.reset(seed=1)
        d0, total = info["target_distance"], 0.0
        while True:
            obs, r, term, trunc, info = env.step(act(obs))
            total += r
            if term or trunc:
                break
        reached = info["stop_reason"] == "target_reached"
        if act.name == "lyapunov_sampled":
            assert term and reached, info
        else:
            assert (term, trunc) == (reached, not reached), info
        # Progress telescopes to |x_T(0)| − |x_T(end)|, plus the arrival bonus.
        bonus = sg.Reward().reached_bonus if reached else 0.0
        assert total == pytest.approx(d0 - info["target_distance"] + bonus)


def test_the_vector_reward_without_a_stop_is_the_full_formula_to_the_bit():
    # A step where no episode stopped skips the string matches: the same bits as the full
    # formula (its zeros added), signed zeros and non-finite values included.
    rng = np.random.default_rng(3)
    before = {"target_distance": np.r_[rng.uniform(0, 9, 60), 0.0, -0.0, np.inf, np.nan]}
    after = {"target_distance": np.r_[rng.uniform(0, 9, 60), 0.0, 0.0, 1.0, 1.0]}
    stops = np.full(64, "", dtype=object)
    fast = sg.Reward()(before, {**after, "stop_reason": stops, "n_stopped": 0}, None)
    full = sg.Reward()(before, {**after, "stop_reason": stops}, None)
    assert fast.tobytes() == full.tobytes()
    # The count the vector env gives is what its stop reasons say, before and after an end.
    env = sg.ShepherdingVectorEnv(3, set={"run.t_max": 0.2}, control_period=0.05)
    env.reset(seed=0)
    counts = []
    for _ in range(6):
        env.step(np.zeros((3, 2)))
        d = env._b.last
        counts.append(d["n_stopped"])
        assert d["n_stopped"] == sum(1 for s in d["stop_reason"] if s)
    assert max(counts) == 3 and counts[-1] < 3, counts
    env.close()


def test_a_reward_fn_replaces_the_default():
    env = sg.ShepherdingEnv(set=SHORT, reward_fn=lambda before, after, a: -after["t"])
    env.reset(seed=1)
    _, r, *_ = env.step(np.zeros(2, dtype=np.float32))
    assert r == pytest.approx(-0.05)


def test_rgb_array_draws_the_field_with_y_up(tmp_path):
    env = sg.ShepherdingEnv(render_mode="rgb_array")
    env.reset(seed=1)
    for _ in range(5):
        env.step(np.zeros(2, dtype=np.float32))
    img = env.render()
    assert img.shape == (480, 480, 3) and img.dtype == np.uint8
    red = np.argwhere((img[:, :, 0] > 180) & (img[:, :, 1] < 90) & (img[:, :, 2] < 90))
    blue = np.argwhere((img[:, :, 2] > 150) & (img[:, :, 0] < 90))
    green = np.argwhere((img[:, :, 1] > 130) & (img[:, :, 0] < 90) & (img[:, :, 2] < 90))
    assert len(red) and len(blue) and len(green)
    # The target (13, 14) is above the goal (0, 0): with +y up its rows are smaller.
    assert red[:, 0].mean() < green[:, 0].mean()


def test_rerun_mode_records_each_episode(tmp_path):
    env = sg.ShepherdingEnv(render_mode="rerun", set=SHORT, out=tmp_path)
    for seed in (1, 2):
        env.reset(seed=seed)
        for _ in range(3):
            env.step(np.ones(2, dtype=np.float32))
    env.close()
    files = sorted(env.unwrapped.recordings)
    assert len(files) == 4 and {f.rsplit(".", 1)[1] for f in files} == {"rrd", "mcap"}
    assert not [p for p in tmp_path.iterdir() if "partial" in p.name]
    # Each episode's two files agree with its summary, read by the formats' own readers.
    pytest.importorskip("rerun")
    pytest.importorskip("mcap")
    checker = pathlib.Path(__file__).resolve().parents[2] / "tests" / "readers" / "check_recordings.py"
    for k, (summary, paths) in enumerate(env.unwrapped.recorded_episodes):
        assert summary["stop_reason"] == "interrupted" and summary["t_end"] == pytest.approx(0.15)
        js = tmp_path / f"summary-{k}.json"
        js.write_text(json.dumps(summary))
        rrd = next(p for p in paths if p.endswith(".rrd"))
        mcap = next(p for p in paths if p.endswith(".mcap"))
        p = subprocess.run([sys.executable, str(checker), rrd, mcap, str(js)], capture_output=True, text=True)
        assert p.returncode == 0, p.stdout + p.stderr


def test_bad_input_raises_a_typed_error():
    with pytest.raises(ValueError, match="obs"):
        sg.ShepherdingEnv(obs="pixels")
    with pytest.raises(ValueError, match="v_max"):
        sg.ShepherdingEnv(v_max=0)
    with pytest.raises(shepherd.ConfigError) as e:
        sg.ShepherdingEnv(set={"model.K1": "x"})
    assert e.value.key == "model.K1"
    with pytest.raises(ValueError, match="control_period"):
        sg.ShepherdingEnv(control_period=-1)
    env = sg.ShepherdingEnv(set=SHORT)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
    # A policy has no state to act on before the first reset (it used to answer zeros for one
    # shepherd and a shape error for a team).
    with pytest.raises(RuntimeError, match="call reset"):
        policies.lyapunov(env)()
    team = sg.ShepherdingVectorEnv(2, set={**SHORT, "scenario.n_shepherds": 2,
                                           "controller.law": "farthest"})
    with pytest.raises(RuntimeError, match="call reset"):
        policies.farthest(team)()
    team.reset(seed=1)
    assert policies.farthest(team)().shape == (2, 2, 2)
    env.reset(seed=1)
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"sheep": 3})
    with pytest.raises(ValueError, match="positions has 1 rows, but this environment has N = 10"):
        env.reset(options={"positions": np.zeros((1, 2))})
    for bad in (np.zeros(4), np.zeros((10, 3)), np.zeros((2, 5, 2))):
        with pytest.raises(ValueError, match=r"positions must have shape \(N, 2\)"):
            env.reset(options={"positions": bad})


def test_reset_options_set_the_swarm_size_and_the_positions():
    # The swarm size where the spaces do not depend on it ("paper"); the positions of the
    # environment's N sheep.
    env = sg.ShepherdingEnv(obs="paper")
    obs, info = env.reset(seed=1, options={"n_sheep": 20})
    assert obs.shape == (4, 2) and env.experiment.n_sheep == 20
    env = sg.ShepherdingEnv(set={"scenario.n_sheep": 3})
    pos = np.array([[3.0, 4.0], [5.0, 5.0], [6.0, 2.0]])
    obs, info = env.reset(options={"positions": pos})
    assert np.array_equal(obs[2:], pos.astype(np.float32))
    assert info["target_distance"] == 5.0


def test_random_starts_vary_the_target_and_shepherd_by_seed_and_are_reproducible():
    env = sg.ShepherdingEnv()
    fixed = [env.reset(seed=s)[0][:2].copy() for s in (1, 2, 3)]
    # By default the target and the shepherd start at the same points in every episode.
    assert all(np.array_equal(f, fixed[0]) for f in fixed)
    opts = {"random_target_start": True, "random_shepherd_start": True}
    starts = [env.reset(seed=s, options=opts)[0][:2].copy() for s in (1, 2, 3)]
    assert len({tuple(x[0]) for x in starts}) == 3 and len({tuple(x[1]) for x in starts}) == 3
    side = 17.0
    for x in starts:
        shepherd_y = x[1]
        assert shepherd_y[0] == side or shepherd_y[1] == side
    # The options hold for later episodes, and the same seed starts the same way.
    again = env.reset(seed=2)[0][:2]
    assert np.array_equal(again, starts[1])


def test_a_settled_start_takes_the_placements_collapse_out_of_the_first_reward():
    placed = sg.ShepherdingEnv()
    settled = sg.ShepherdingEnv(set={"scenario.settle": 0.5})
    for seed in (1, 2, 3):
        placed.reset(seed=seed)
        settled.reset(seed=seed)
        r0 = placed.step(np.zeros(2))[1]
        r1 = settled.step(np.zeros(2))[1]
        # Placed: the swarm contracts onto the target whatever the action; settled: it is at rest.
        assert r0 > 1.0 and abs(r1) < 0.05, (seed, r0, r1)
    opt = sg.ShepherdingEnv()
    obs, _ = opt.reset(seed=2, options={"settle": 0.5})
    assert np.array_equal(obs, settled.reset(seed=2)[0])
    with pytest.raises(shepherd.ConfigError, match="scenario.settle") as e:
        opt.reset(options={"settle": -1.0})
    assert e.value.key == "scenario.settle"


def test_the_training_example_runs_and_scores_against_both_laws(tmp_path):
    root = pathlib.Path(__file__).resolve().parents[2]
    png = tmp_path / "curve.png"
    p = subprocess.run(
        [sys.executable, str(root / "examples" / "python" / "train.py"), "--iterations", "2",
         "--population", "4", "--train-seeds", "1", "--test-seeds", "2", "--t-max", "3",
         "--plot", str(png)],
        capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "iteration  2:" in p.stdout
    for name in ("learnt", "lyapunov_sampled", "farthest"):
        assert name in p.stdout
    assert png.stat().st_size > 10_000


def test_the_guide_gym_example_runs():
    root = pathlib.Path(__file__).resolve().parents[2]
    text = (root / "docs" / "guide" / "python.md").read_text()
    section = text.split("## Learning a shepherd", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    ns = {}
    exec(compile(code, "docs/guide/python.md", "exec"), ns)
    assert ns["obs"].shape == (4, 2) and ns["info"]["t"] == pytest.approx(0.05)
    assert ns["envs"].num_envs == 64
    ns["envs"].close()


def test_actions_of_the_wrong_shape_are_refused_in_the_spaces_terms():
    env = sg.ShepherdingEnv(set={"scenario.n_sheep": 5})
    env.reset(seed=1)
    for bad in ([0.1, 0.2, 0.3], [[0.1, 0.2]], 0.5):
        with pytest.raises(ValueError, match=r"action must have shape \(2,\), got"):
            env.step(bad)
    # The environment was not stepped by the refused actions.
    obs, *_ = env.step([0.0, 0.0])
    assert env.observation_space.contains(obs)
    venv = sg.ShepherdingVectorEnv(3, set={"scenario.n_sheep": 5})
    venv.reset(seed=1)
    with pytest.raises(ValueError, match=r"actions must have shape \(3, 2\), got \(2,\)"):
        venv.step(np.zeros(2))
    venv.close()


def test_render_without_a_render_mode_warns_and_returns_none():
    env = sg.ShepherdingEnv(set={"scenario.n_sheep": 5})
    env.reset(seed=1)
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert env.render() is None


def test_actions_beyond_v_max_are_clipped_per_component_and_said_so():
    # One env and the vector env: a component beyond ±v_max is held at the bound, the episode
    # is the one stepped with the bounded action, and info says which episodes were clipped.
    v = 3.0
    one, bounded = sg.ShepherdingEnv(set=SHORT, v_max=v), sg.ShepherdingEnv(set=SHORT, v_max=v)
    one.reset(seed=5), bounded.reset(seed=5)
    o1, r1, *_, i1 = one.step(np.array([7.5, -1.0]))
    o2, r2, *_, i2 = bounded.step(np.array([3.0, -1.0]))
    assert i1["clipped"] and not i2["clipped"]
    assert np.array_equal(o1, o2) and r1 == r2
    vec = sg.ShepherdingVectorEnv(3, set=SHORT, v_max=v)
    vec.reset(seed=5)
    a = np.array([[7.5, -1.0], [1.0, 2.0], [-3.5, -9.0]])
    obs, rewards, _, _, info = vec.step(a)
    assert info["clipped"].tolist() == [True, False, True]
    assert np.array_equal(obs[0], o1)
    with pytest.raises(ValueError, match="the action of environment 0 is not finite"):
        vec.step(np.array([[np.nan, 0.0], [0.0, 0.0], [0.0, 0.0]]))
