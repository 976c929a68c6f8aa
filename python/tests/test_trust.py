"""Nothing silently wrong: a Python law's exception stops a sweep unfinished (and a re-run
runs its runs), its NaN is its own failure, and a sweep resumes only with the law that made
its records (told by a fingerprint of the function, across processes)."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import shepherd

SMALL = {"sweep.n_sheep": [5, 6], "sweep.seeds": [1, 2], "run.t_max": 2.0}


def sweep_of(law, out, **kw):
    return shepherd.sweep(
        set={**SMALL, "sweep.controllers": [law]}, out=out, jobs=2, progress=False, **kw
    )


def test_a_law_returning_nan_is_its_own_failure_not_the_integrators():
    with pytest.raises(shepherd.SimulationError) as e:
        shepherd.load().run(controller=lambda *a: (float("nan"), float("nan")))
    assert str(e.value).startswith("the run failed: law <lambda> returned NaN at t = 0")
    assert e.value.run.stop_reason == "controller_non_finite"
    assert "underflow" not in str(e.value) and "chatter" not in str(e.value)


K = 2.0


def push_k(x_T, y, w_T, xdot_T):
    return K * (np.asarray(x_T) * 1.2 - y)


shepherd.register_controller("push_k", law=push_k)


def test_a_sweep_refuses_records_of_a_law_that_changed_and_fresh_starts_over(in_tmp):
    global K
    first = sweep_of("push_k", in_tmp / "sw")
    assert len(first.runs) == 4
    K = 0.0  # what the law reads changed: it now stands still
    try:
        with pytest.raises(shepherd.OutputError) as e:
            sweep_of("push_k", in_tmp / "sw")
        msg = str(e.value)
        assert "runs of law push_k were made by push_k (python " in msg and "--fresh" in msg
        old, new = [part.split("(python ")[1].split(")")[0] for part in msg.split("this one is")]
        assert old != new and len(old) == len(new) == 16
        # Not the old outcomes under the new law: started over, the runs are the new law's.
        fresh = sweep_of("push_k", in_tmp / "sw", fresh=True)
        assert len(fresh.runs) == 4
        ends = lambda sw: sorted(r["summary"]["x_T_final"][0] for r in sw.runs)
        assert ends(fresh) != ends(first)
    finally:
        K = 2.0


SCRIPT = """
import sys, numpy as np, shepherd
gain = {gain}
def push(x_T, y, w_T, xdot_T):
    return gain * (np.asarray(x_T) * 1.2 - y)
shepherd.register_controller("push", law=push)
try:
    sw = shepherd.sweep(set={{**{small}, "sweep.controllers": ["push"]}}, out=sys.argv[1], progress=False)
except shepherd.OutputError as e:
    print("refused:", e)
else:
    print("runs:", len(sw.runs))
"""


def run_script(tmp, gain):
    script = tmp / f"push_{gain}.py"
    script.write_text(textwrap.dedent(SCRIPT.format(gain=gain, small=repr(SMALL))))
    p = subprocess.run([sys.executable, str(script), str(tmp / "sw")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return p.stdout.strip()


def test_a_law_re_registered_in_a_new_process_is_told_by_its_fingerprint(in_tmp):
    assert run_script(in_tmp, 2.0) == "runs: 4"
    # Another body under the same name, in another process: refused.
    out = run_script(in_tmp, 0.5)
    assert out.startswith("refused:") and "push (python " in out, out
    # The same function again, in a third process: the same fingerprint, the folder resumes.
    assert run_script(in_tmp, 2.0) == "runs: 4"
    status = json.loads((in_tmp / "sw" / "status.json").read_text())
    assert status["complete"] is True


def flaky(x_T, y, w_T, xdot_T, swarm):
    # Fails for one size while asked to from outside (what the fingerprint does not see).
    if os.environ.get("SHEPHERD_TEST_FAIL") and len(swarm) == 6:
        raise ValueError("boom at six")
    return 2.0 * (np.asarray(x_T) * 1.2 - y)


shepherd.register_controller("flaky", law=flaky, swarm=True)


def test_an_exception_in_a_sweep_stops_it_unfinished_and_a_rerun_runs_those_runs(in_tmp, monkeypatch):
    monkeypatch.setenv("SHEPHERD_TEST_FAIL", "1")
    with pytest.raises(ValueError, match="boom at six") as e:
        sweep_of("flaky", in_tmp / "sw")
    assert any(f.name == "flaky" for f in e.traceback)
    folder = in_tmp / "sw"
    status = json.loads((folder / "status.json").read_text())
    assert status["complete"] is False
    assert "N=6 flaky seed" in status["error"] and "ValueError: boom at six" in status["error"]
    recorded = [json.loads(l) for l in (folder / "runs.jsonl").read_text().splitlines()]
    assert all(r["n_sheep"] != 6 for r in recorded)
    assert all(r["summary"]["stop_reason"] != "controller_error" for r in recorded)
    monkeypatch.delenv("SHEPHERD_TEST_FAIL")
    sw = sweep_of("flaky", folder)
    assert sorted(r["n_sheep"] for r in sw.runs) == [5, 5, 6, 6]
    assert json.loads((folder / "status.json").read_text())["complete"] is True
    whole = sweep_of("flaky", in_tmp / "whole")
    assert (folder / "outcomes.csv").read_text() == (in_tmp / "whole" / "outcomes.csv").read_text()


def test_how_each_stop_reason_ends_an_episode_comes_from_rust():
    # The environments take each episode's ends from Rust (StopReason::ends_episode_as); the
    # table Rust exports says the same of every reason.
    reasons = shepherd._shepherd.STOP_REASONS
    terminal = frozenset(k for k, v in reasons.items() if v["ends_episode"] == "terminated")
    truncated = frozenset(k for k, v in reasons.items() if v["ends_episode"] == "truncated")
    assert set(reasons) == terminal | truncated and not terminal & truncated
    assert {"controller_error", "controller_non_finite", "target_reached", "collision"} <= terminal
    assert truncated == {"t_max", "wall_limit", "interrupted"}
    assert all(reasons[r]["failure"] for r in ("controller_error", "controller_non_finite"))


def test_a_policy_whose_law_returns_nan_raises_instead_of_acting():
    import gymnasium

    import shepherd.gym  # noqa: F401
    from shepherd.gym import policies

    shepherd.register_controller("nan_policy", law=lambda *a: (float("nan"), 0.0))
    env = gymnasium.make("shepherd/Shepherding-v0")
    env.reset(seed=1)
    with pytest.raises(shepherd.SimulationError, match=r"law nan_policy returned \(NaN, 0\) at t = 0"):
        policies.law(env, "nan_policy")()
    env.close()
