"""Nothing silently wrong, round two: what two new users found in their first hours (the
environments' conventions, the sweep's warnings, a plain law's answer for a team). Each test
failed on the tree before the fix."""

import json
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import shepherd  # noqa: E402
import shepherd.gym as sg  # noqa: E402
from shepherd.gym import multi  # noqa: E402

SHORT = {"run.t_max": 1.0}


def test_a_step_after_the_end_is_refused_and_pays_nothing_again():
    # Reached: the target starts inside a wide stop radius, so the first step ends it.
    reached = sg.ShepherdingEnv(set={**SHORT, "run.stop_radius": 25.0})
    reached.reset(seed=1)
    _, r, terminated, truncated, _ = reached.step(np.zeros(2))
    assert terminated and not truncated and r >= 10.0
    with pytest.raises(RuntimeError, match="the episode is over"):
        reached.step(np.zeros(2))
    # Truncated at t_max, likewise; a reset starts again.
    short = sg.ShepherdingEnv(set={"run.t_max": 0.1})
    short.reset(seed=1)
    ends = [short.step(np.zeros(2))[3] for _ in range(2)]
    assert ends == [False, True]
    with pytest.raises(RuntimeError, match="call reset"):
        short.step(np.zeros(2))
    short.reset(seed=1)
    assert short.step(np.zeros(2))[3] is False
    # The vector environment's autoreset is unaffected: the step after the end starts the
    # next episode (reward 0), and it goes on.
    vec = sg.ShepherdingVectorEnv(2, set={"run.t_max": 0.1}, threads=1)
    vec.reset(seed=1)
    truncs = [vec.step(np.zeros((2, 2)))[3].tolist() for _ in range(3)]
    assert truncs == [[False, False], [True, True], [False, False]]


def test_spaces_are_fixed_for_an_environments_life():
    env = sg.ShepherdingEnv(set=SHORT)
    env.reset(seed=1)
    with pytest.raises(ValueError, match="positions has 5 rows, but this environment has N = 10"):
        env.reset(options={"positions": np.random.default_rng(0).uniform(0, 10, (5, 2))})
    with pytest.raises(ValueError, match=r"n_sheep = 5: .* N = 10 .* \(12, 2\) would become \(7, 2\)"):
        env.reset(options={"n_sheep": 5})
    assert env.observation_space.shape == (12, 2) and env.experiment.n_sheep == 10
    # Where no space depends on N ("paper"), the option changes the swarm.
    paper = sg.ShepherdingEnv(set=SHORT, obs="paper")
    obs, _ = paper.reset(seed=1, options={"n_sheep": 5})
    assert obs.shape == (4, 2) and paper.experiment.n_sheep == 5
    # Every multi-agent form: positions of another count name both counts.
    for mode in ("paper", "full"):
        par = multi.parallel_env(set=SHORT, obs=mode)
        with pytest.raises(ValueError, match="positions has 12 rows, but this environment has N = 10"):
            par.reset(options={"positions": np.random.default_rng(1).uniform(0, 10, (12, 2))})
        par.reset(seed=1)
        assert par.state().shape == par.state_space.shape


def test_every_environment_constructor_refuses_what_it_does_not_know():
    with pytest.raises(TypeError, match="n_sheep"):
        sg.ShepherdingVectorEnv(4, n_sheep=50)
    with pytest.raises(TypeError, match="obs_mode"):
        gymnasium.make_vec("shepherd/Shepherding-v0", num_envs=4, obs_mode="paper")
    with pytest.raises(TypeError, match="obs_mode"):
        sg.ShepherdingEnv(obs_mode="paper")
    with pytest.raises(TypeError, match="n_agents"):
        multi.ShepherdingParallelVectorEnv(2, n_agents=3)
    with pytest.raises(TypeError, match="n_agents"):
        multi.parallel_env(n_agents=3)


def test_a_vector_environment_says_what_actions_it_takes_and_whose_is_not_finite():
    vec = multi.ShepherdingParallelVectorEnv(3, set=SHORT, threads=1)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must be an array of shape \(3, 2, 2\), not a dict"):
        vec.step({"shepherd_0": np.zeros(2), "shepherd_1": np.zeros(2)})
    a = np.zeros((3, 2, 2))
    a[2, 1, 0] = np.nan
    with pytest.raises(ValueError, match="the action of environment 2, shepherd 1 is not finite"):
        vec.step(a)
    one = sg.ShepherdingVectorEnv(3, set=SHORT, threads=1)
    one.reset(seed=0)
    b = np.zeros((3, 2))
    b[1, 1] = np.inf
    with pytest.raises(ValueError, match="the action of environment 1 is not finite"):
        one.step(b)
    with pytest.raises(ValueError, match="not a dict"):
        one.step({"a": 1})


def test_a_count_out_of_range_names_its_real_range():
    env = sg.ShepherdingEnv(obs="paper")
    for bad in (-3, 0):
        with pytest.raises(shepherd.ConfigError, match=r"1 (to|and) 100000"):
            env.reset(options={"n_sheep": bad})
    with pytest.raises(shepherd.ConfigError, match="expected a whole number from 1 to 1000"):
        shepherd.load(set={"scenario.n_shepherds": -1})


def test_a_sweep_warns_as_the_command_line_prints(in_tmp):
    # Two targets with the default goals share the origin: those cells cannot succeed.
    sets = {"sweep.vary": {"scenario.n_targets": [1, 2]}, "sweep.controllers": ["farthest"],
            "sweep.n_sheep": [6], "sweep.seeds": [1, 1], "run.t_max": 0.5,
            "controller.sample_period": 0.05}
    with pytest.warns(UserWarning) as caught:
        sw = shepherd.sweep(set=sets, out=in_tmp / "sw", jobs=1, progress=False)
    told = [str(w.message) for w in caught]
    assert any("share a goal" in w and w.endswith("(in n_targets=2)") for w in told), told
    assert told == sw.warnings
    # The same lines as `shepherd sweep` prints.
    assert any("model.K1 applies only to" in w for w in told)


def test_a_plain_law_that_answers_for_a_team_is_told_how_to_be_a_team_law():
    exp = shepherd.load(set={**SHORT, "scenario.n_shepherds": 2, "controller.law": "farthest"})

    def both(x_T, y, w_T, xdot_T):
        return np.zeros((2, 2))

    with pytest.raises(shepherd.ConfigError) as e:
        exp.run(controller=both)
    msg = str(e.value)
    assert "it must return (ux, uy), two numbers" in msg
    assert "shepherd.Controller(law, team=True)" in msg
    assert "\n" not in msg and "  " not in msg


def test_the_command_line_and_python_tell_a_study_the_same_warnings(in_tmp, cli):
    # A sweep: its cells' warnings, and on a second run the folder's (begun by another build:
    # its provenance.json names another revision).
    sets = ["sweep.vary={\"scenario.n_targets\"=[1,2]}", "sweep.controllers=[\"farthest\"]",
            "sweep.n_sheep=[6]", "sweep.seeds=[1,1]", "run.t_max=0.5",
            "controller.sample_period=0.05"]
    flags = [a for s in sets for a in ("--set", s)]

    def by_cli():
        code, _, err = cli("sweep", *flags, "--out", "by-cli", "-q", cwd=in_tmp)
        assert code == 0, err
        return [l.removeprefix("warning: ") for l in err.splitlines() if l.startswith("warning: ")]

    def by_python():
        # In a process of its own: the laws this test session registered would be named too.
        script = textwrap.dedent(f"""
            import json, warnings, shepherd
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                sw = shepherd.sweep(set={sets!r}, out="by-python", jobs=1, progress=False)
            told = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
            assert told == sw.warnings, (told, sw.warnings)
            print(json.dumps(told))
        """)
        p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           cwd=in_tmp)
        assert p.returncode == 0, p.stderr
        return [w.replace("by-python", "by-cli") for w in json.loads(p.stdout)]

    first = by_cli()
    assert first and first == by_python()
    for folder in ("by-cli", "by-python"):
        prov = in_tmp / folder / "provenance.json"
        doc = json.loads(prov.read_text())
        doc.update({"version": "0.0.0", "git_revision": "0" * 40})
        prov.write_text(json.dumps(doc))
    again = by_cli()
    assert again == by_python()
    assert again[:-1] == first and "was begun by build" in again[-1]
    # A comparison: the method `auto` stands for.
    code, _, err = cli("compare", "--integrators", "auto", "--tol", "1e-4", "--t-max", "0.5",
                       "--no-rrd", "--repeats", "1", "--out", "c1", cwd=in_tmp)
    assert code == 0, err
    first = err.splitlines()[0]
    assert first.startswith("--integrators auto is auto: rkc")
    with pytest.warns(UserWarning) as caught:
        shepherd.compare(shepherd.load(set={"run.t_max": 0.5}), integrators=["auto"],
                         tol=[1e-4], rrd=False, repeats=1, out="c2", progress=False)
    assert [str(w.message) for w in caught] == [first]
