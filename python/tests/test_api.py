"""The Python package against the command line and against itself: the same summaries, the
same arrays as the CSV, Python laws through the same integrators, events and studies, every
exception kind, Ctrl-C and threads."""

import _thread
import csv
import json
import pathlib
import signal
import threading
import time

import numpy as np
import pytest

import shepherd
from conftest import without_wall

PRESETS = sorted((pathlib.Path(__file__).resolve().parents[2] / "experiments").glob("*.toml"))


@pytest.mark.parametrize("preset", PRESETS, ids=lambda p: p.stem)
def test_summary_is_the_command_lines_json(preset, cli_json):
    # Each preset's whole run (a sweep file runs its base experiment), 5 s for all of them.
    run = shepherd.load(preset).run(states=False)
    assert without_wall(run.summary) == without_wall(cli_json(preset))


def test_overrides_are_the_command_lines(cli_json):
    sets = {"run.t_max": 5.0, "scenario.n_sheep": 20, "integrator.method": "rkc"}
    run = shepherd.load(set=sets).run(states=False)
    args = [a for k, v in sets.items() for a in ("--set", f"{k}={json.dumps(v)}")]
    assert without_wall(run.summary) == without_wall(cli_json(*args))


def test_the_default_experiment_is_fig1a_and_its_config_is_resolved():
    exp = shepherd.load()
    assert exp.name == "fig1a" and exp.n_sheep == 10
    c = exp.config
    assert c["model"]["K1"] == 1.5 and c["controller"]["law"] == "lyapunov"
    # Fig. 1a under integrator.method = "auto" (the preset file itself names dopri5).
    assert c["integrator"]["method"] == "auto"
    assert shepherd.load(PRESETS[0].parent / "fig1a.toml").config["integrator"]["method"] == "dopri5"
    assert exp.run(states=False).summary["method_choice"] == "auto: rkc (stiff: m_a·N = 100 ≥ 20)"
    assert shepherd.load(set={"model.K1": 3.0}).config["model"]["K1"] == 3.0
    assert exp.with_set({"model.K1": 3.0}).config == shepherd.load(set={"model.K1": 3.0}).config
    assert exp.with_set({"controller.c1": 3.0}).warnings == [
        "controller.c1 applies only to the farthest, farthest_assigned, farthest_sectors laws and is ignored"
    ]
    assert "[controller]" in exp.to_toml()
    # A sweep file is its base experiment here, and says so, as `shepherd run` does.
    (ignored,) = shepherd.load(PRESETS[0].parent / "fig2.toml").warnings
    assert ignored.startswith("[sweep] is ignored by a command that runs one experiment"), ignored


def test_overrides_may_be_the_command_lines_strings():
    as_dict = shepherd.load(set={"model.K1": 3.0, "controller.law": "farthest"}).config
    assert shepherd.load(set=["model.K1=3", 'controller.law="farthest"']).config == as_dict
    assert shepherd.load(set=("model.K1=3.0", "controller.law=farthest")).config == as_dict
    assert shepherd.load().with_set("model.K1=3").config["model"]["K1"] == 3.0
    # Checked as --set is, and anything else is refused with what to give.
    with pytest.raises(shepherd.ConfigError, match="model.K1"):
        shepherd.load(set="model.K1")
    with pytest.raises(shepherd.ConfigError, match="run.t_max"):
        shepherd.load().with_set(["run.t_max=-1"])
    with pytest.raises(shepherd.ConfigError, match='give a dict .* or "key=value" strings, got 3'):
        shepherd.load(set=3)
    with pytest.raises(shepherd.ConfigError, match="got 1.5"):
        shepherd.load(set=["model.K1=3", 1.5])


def test_numpy_scalars_are_the_numbers_they_hold():
    # np.arange gives np.int64, which is no Python int; read as a float, an integer key
    # refused it.
    n, t_max = np.arange(20, 21)[0], np.float32(2.5)
    assert shepherd.load(set={"scenario.n_sheep": n, "run.t_max": t_max, "output.csv": np.bool_(False)}).config == (
        shepherd.load(set={"scenario.n_sheep": 20, "run.t_max": 2.5, "output.csv": False}).config
    )
    start = shepherd.load(set={"scenario.target_start": np.array([1, 3])}).config["scenario"]
    assert start["target_start"] == [1.0, 3.0]


def test_whole_number_arguments_are_checked(in_tmp):
    for bad in (-1, 0, 1.5, True):
        with pytest.raises(shepherd.ConfigError, match="jobs must be a whole number"):
            shepherd.sweep(set={"sweep.seeds": [1, 1]}, jobs=bad, out=in_tmp / "s")
    with pytest.raises(shepherd.ConfigError, match="record_failures must be a whole number ≥ 0"):
        shepherd.sweep(set={"sweep.seeds": [1, 1]}, record_failures=-2, out=in_tmp / "s")
    assert not (in_tmp / "s").exists()


def test_arrays_are_the_csv_columns(in_tmp):
    exp = shepherd.load(set={"run.t_max": 20.0})
    run = exp.run(out=in_tmp, csv=True)
    (path,) = run.files
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(run.t)
    col = lambda name: np.array([float(r[name]) for r in rows])  # noqa: E731
    n = exp.n_sheep
    assert run.sheep.shape == (len(run.t), n, 2)
    assert run.target.shape == run.shepherd.shape == (len(run.t), 2)
    np.testing.assert_array_equal(run.t, col("t"))
    np.testing.assert_array_equal(run.V, col("V"))
    np.testing.assert_array_equal(run.target_distance, col("target_distance"))
    np.testing.assert_array_equal(run.tracking_error, col("tracking_error"))
    np.testing.assert_array_equal(run.min_pair_distance, col("min_pair_distance"))
    np.testing.assert_array_equal(run.target[:, 0], col("target_x"))
    np.testing.assert_array_equal(run.target[:, 1], col("target_y"))
    np.testing.assert_array_equal(run.shepherd[:, 0], col("shepherd_x"))
    np.testing.assert_array_equal(run.shepherd[:, 1], col("shepherd_y"))
    np.testing.assert_array_equal(run.sliding, np.array([r["mode"] == "sliding" for r in rows]))
    assert run.sliding.any() and not run.sliding[0]
    # The target is a sheep: its row of `sheep` is `target`.
    np.testing.assert_array_equal(run.sheep[:, 0, :], run.target)
    assert run.events[0]["kind"] == "start" and run.events[-1]["kind"] == run.stop_reason


def farthest_in_python(c1=2.0, c2=0.5, c3=1.0):
    """The farthest-agent baseline written in Python, in the order the Rust law computes it."""

    def farthest_py(x_T, y, w_T, xdot_T):
        r0, r1 = x_T[0] - y[0], x_T[1] - y[1]
        d = np.hypot(r0, r1)
        ny = np.hypot(y[0], y[1])
        away = c3 / ny if ny > 0.0 else 0.0
        a = c1 / d - c2 / (d * d * d)
        return a * r0 + away * y[0], a * r1 + away * y[1]

    return farthest_py


@pytest.mark.parametrize("method", ["dopri5", "rkc", "rk4"])
def test_the_baseline_in_python_reproduces_the_built_in_law(method):
    sets = {"controller.law": "farthest", "run.t_max": 10.0, "integrator.method": method}
    if method == "rk4":
        sets["integrator.dt"] = 1e-3
    exp = shepherd.load(set=sets)
    builtin = exp.run()
    mine = exp.run(controller=farthest_in_python())
    assert mine.summary["controller"] == "farthest_py"
    assert mine.summary["shepherd_dynamics"] == "raw"
    assert len(mine.t) == len(builtin.t)
    # The same arithmetic in the same order: the runs agree bit for bit.
    np.testing.assert_array_equal(mine.sheep, builtin.sheep)
    np.testing.assert_array_equal(mine.shepherd, builtin.shepherd)
    a, b = without_wall(mine.summary), without_wall(builtin.summary)
    a.pop("controller"), b.pop("controller")
    assert a == b


def test_a_swarm_law_reads_every_position_read_only():
    seen = {}

    def collect(x_T, y, w_T, xdot_T, swarm):
        seen["shape"] = swarm.shape
        seen["writeable"] = swarm.flags.writeable
        seen["target_row"] = np.array_equal(swarm[0], x_T)
        far = swarm[np.argmax(np.hypot(swarm[:, 0], swarm[:, 1]))]
        return 0.5 * (far[0] - y[0]), 0.5 * (far[1] - y[1])

    exp = shepherd.load(set={"run.t_max": 2.0})
    run = exp.run(controller=shepherd.Controller(collect, name="collect", swarm=True))
    assert seen == {"shape": (10, 2), "writeable": False, "target_row": True}
    assert run.summary["controller"] == "collect"


def behind_factory(k=2.0, d=1.0):
    def behind(x_T, y, w_T, xdot_T):
        r = np.hypot(x_T[0], x_T[1])
        yd = x_T * (1.0 + d / r)
        return k * (yd[0] - y[0]), k * (yd[1] - y[1])

    return behind


shepherd.register_controller(
    "behind_py",
    factory=behind_factory,
    params={"k": (2.0, "approach gain"), "d": (1.0, "standoff")},
    describe="stand d behind the target (a test law)",
)


def test_a_registered_python_law_is_a_law_like_the_built_in_ones(cli_json):
    laws = shepherd.controllers()
    assert {"lyapunov", "farthest", "behind_py"} <= set(laws)
    assert laws["behind_py"]["params"]["k"] == (2.0, "approach gain")
    exp = shepherd.load(set={"controller.law": "behind_py", "controller.k": 3.0, "run.t_max": 5.0})
    assert exp.config["controller"] == {"law": "behind_py", "k": 3.0, "d": 1.0}
    by_name = exp.run()
    by_function = shepherd.load(set={"run.t_max": 5.0}).run(controller=behind_factory(k=3.0))
    np.testing.assert_array_equal(by_name.sheep, by_function.sheep)
    with pytest.raises(shepherd.ConfigError, match="already registered"):
        shepherd.register_controller("behind_py", law=behind_factory())
    with pytest.raises(shepherd.ConfigError, match="params k: the default must be a number"):
        shepherd.register_controller("unused_py", law=behind_factory(), params={"k": "fast"})
    with pytest.raises(shepherd.ConfigError, match="no controller takes it") as e:
        shepherd.load(set={"controller.law": "behind_py", "controller.kk": 1.0})
    assert e.value.key == "controller.kk"


def test_a_python_law_in_a_sweep(in_tmp):
    sw = shepherd.sweep(
        set={
            "sweep.controllers": ["lyapunov", "behind_py"],
            "sweep.n_sheep": [10],
            "sweep.seeds": [1, 3],
            "run.t_max": 20.0,
        },
        jobs=2,
        out=in_tmp / "sw",
    )
    assert len(sw.runs) == 6
    laws = sorted({r["summary"]["controller"] for r in sw.runs})
    assert laws == ["behind_py", "lyapunov"]
    assert sorted(o["controller"] for o in sw.outcomes) == ["behind_py", "lyapunov"]
    for o in sw.outcomes:
        assert o["runs"] == 3
    # The sweep's runs of the Python law are the runs one gets by hand.
    by_hand = shepherd.load(
        set={"controller.law": "behind_py", "run.t_max": 20.0, "scenario.seed": 2}
    ).run(states=False)
    (rec,) = [r for r in sw.runs if r["summary"]["controller"] == "behind_py" and r["summary"]["seed"] == 2]
    assert rec["summary"]["stop_reason"] == by_hand.stop_reason
    assert rec["summary"]["t_end"] == by_hand.summary["t_end"]


def test_a_python_law_in_a_comparison(in_tmp):
    exp = shepherd.load(set={"run.t_max": 5.0})
    cmp = shepherd.compare(
        exp,
        integrators=["dopri5", "rkc"],
        tol=[1e-4, 1e-7],
        controller=behind_factory(),
        out=in_tmp / "cmp",
        rrd=False,
        repeats=1,
    )
    rows = cmp.results
    assert sorted((r["method"], r["rtol"]) for r in rows) == [
        ("dopri5", 1e-7), ("dopri5", 1e-4), ("rkc", 1e-7), ("rkc", 1e-4)
    ]
    for m in ("dopri5", "rkc"):
        tight, loose = sorted((r for r in rows if r["method"] == m), key=lambda r: r["rtol"])
        assert 0 < tight["state_error_max"] < loose["state_error_max"]
        assert tight["rhs_evals"] > loose["rhs_evals"]
    assert all(r["dynamics"] == "raw" and r["failures"] == 0 for r in rows)


def test_progress_reaches_a_log_as_plain_lines(in_tmp, capsys):
    # pytest's captured stderr is not a terminal, as in a notebook or a batch log; capsys sees
    # only what goes through sys.stderr, where a notebook shows it.
    exp = shepherd.load(set={"run.t_max": 5.0})
    exp.run(progress=1e-9)
    err = capsys.readouterr().err
    assert "\r" not in err
    times = [float(line.split()[3]) for line in err.splitlines() if line.startswith("progress: t = ")]
    assert len(times) >= 10 and times == sorted(times) and times[-1] <= 5.0, err
    exp.run()
    assert "progress:" not in capsys.readouterr().err, "off by default"
    shepherd.sweep(
        set={"sweep.n_sheep": [5], "sweep.seeds": [1, 2], "run.t_max": 2.0},
        out=in_tmp / "sw",
        progress=1e-9,
    )
    err = capsys.readouterr().err
    assert any("/4 runs (" in line for line in err.splitlines()), err
    for bad in (0, -1.0, "soon"):
        with pytest.raises(shepherd.ConfigError, match="progress"):
            exp.run(progress=bad)


def test_bad_input_is_a_config_error_with_the_command_lines_message(cli):
    with pytest.raises(shepherd.ConfigError) as e:
        shepherd.load(set={"run.t_max": -1.0})
    assert isinstance(e.value, ValueError) and e.value.key == "run.t_max"
    code, _, err = cli("run", "--set", "run.t_max=-1.0")
    assert code == 2 and err.strip() == f"shepherd: error: {e.value}"
    with pytest.raises(shepherd.ConfigError, match="invalid type") as e:
        shepherd.load(set={"run.t_max": "long"})
    assert e.value.key == "run.t_max"
    with pytest.raises(shepherd.ConfigError, match="is not a controller"):
        shepherd.load(set={"controller.law": "nope"})
    with pytest.raises(shepherd.ConfigError, match="cannot read"):
        shepherd.load("no/such/file.toml")
    with pytest.raises(shepherd.ConfigError, match="not callable"):
        shepherd.load().run(controller=42)


def test_a_numerical_failure_is_a_simulation_error_that_says_when(cli):
    exp = shepherd.load(set={"integrator.max_steps": 5})
    with pytest.raises(shepherd.SimulationError) as e:
        exp.run()
    assert e.value.run.stop_reason == "max_steps"
    assert e.value.time == e.value.run.summary["t_end"] > 0
    code, _, err = cli("run", "--set", "integrator.max_steps=5", "--no-csv", "--no-rrd", "--no-mcap")
    assert code == 3 and err.strip().splitlines()[-1] == f"shepherd: error: {e.value}"


def test_an_unusable_output_is_an_output_error(in_tmp):
    (in_tmp / "file").write_text("not a folder")
    with pytest.raises(shepherd.OutputError) as e:
        shepherd.load().run(out=in_tmp / "file", csv=True)
    assert isinstance(e.value, OSError) and "not a folder" in str(e.value)
    assert e.value.path == str(in_tmp / "file")
    assert (in_tmp / "file").read_text() == "not a folder"


def test_an_exception_in_a_python_law_propagates_with_its_traceback():
    calls = []

    def broken(x_T, y, w_T, xdot_T):
        calls.append(1)
        if len(calls) > 100:
            raise ZeroDivisionError("my law divided by zero")
        return 0.0, 0.0

    with pytest.raises(ZeroDivisionError, match="my law divided by zero") as e:
        shepherd.load().run(controller=broken)
    assert any(f.name == "broken" for f in e.traceback)
    # The run stopped at once: the law was not called again after it raised.
    assert len(calls) == 101

    with pytest.raises(ValueError, match="must return"):
        shepherd.load().run(controller=lambda *a: (1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="returned 'ab'; it must return"):
        shepherd.load().run(controller=lambda *a: "ab")


def test_ctrl_c_stops_the_run_with_its_files_finished(in_tmp, request):
    # A process that started with SIGINT ignored (a background job of a non-interactive
    # shell) has no Python handler for it, and interrupt_main would be lost: give it one.
    previous = signal.getsignal(signal.SIGINT)
    if previous is not signal.default_int_handler:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        request.addfinalizer(lambda: signal.signal(signal.SIGINT, previous))
    # No step limit (0): the long run is meant, and is interrupted long before its end.
    exp = shepherd.load(set={"run.t_max": 1e6, "controller.law": "farthest", "integrator.max_steps": 0})
    timer = threading.Timer(0.5, _thread.interrupt_main)
    timer.start()
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        exp.run(out=in_tmp, rrd=True, mcap=True)
    assert time.monotonic() - t0 < 60
    names = sorted(p.name for p in in_tmp.iterdir())
    assert names == ["fig1a.mcap", "fig1a.rrd"], names


def test_two_threads_run_in_parallel_with_the_gil_released():
    # Two runs on two threads, each with a Python law that notes the time of every call it
    # gets: the runs overlap in time (each has calls while the other is under way), which
    # they could not if a run held the GIL from start to end. N = 50: the Rust RHS is most
    # of the work, the law's call the only part that takes the GIL.
    exps = [
        shepherd.load(set={"scenario.seed": s, "scenario.n_sheep": 50, "run.t_max": 30.0})
        for s in (1, 2)
    ]
    calls = [[], []]

    def law_of(i):
        def behind(x_T, y, w_T, xdot_T):
            calls[i].append(time.monotonic())
            return 2.0 * (x_T * (1.0 + 1.0 / np.hypot(*x_T)) - y)
        return behind

    alone = [e.run(states=False, controller=law_of(i)).summary for i, e in enumerate(exps)]
    calls = [[], []]
    results = [None, None]

    def work(i):
        results[i] = exps[i].run(states=False, controller=law_of(i)).summary

    threads = [threading.Thread(target=work, args=(i,)) for i in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert [without_wall(r) for r in results] == [without_wall(s) for s in alone]
    (a0, a1), (b0, b1) = [(c[0], c[-1]) for c in calls]
    # Each run has law calls inside the other's span, on both sides of its own middle.
    assert max(a0, b0) < min(a1, b1), (a0, a1, b0, b1)
    overlap = min(a1, b1) - max(a0, b0)
    inside = [sum(1 for t in c if max(a0, b0) <= t <= min(a1, b1)) for c in calls]
    assert min(inside) >= 100, (overlap, inside, [len(c) for c in calls])


def test_a_sweep_from_python_writes_the_command_lines_folder_byte_for_byte(in_tmp, cli):
    sets = {"sweep.n_sheep": [5], "sweep.seeds": [1, 3], "run.t_max": 10.0}
    sw = shepherd.sweep(set=sets, jobs=2, out=in_tmp / "py")
    # The runs handed over from Rust are the folder's runs.jsonl, record for record and key
    # for key in order.
    lines = (in_tmp / "py" / "runs.jsonl").read_text().splitlines()
    assert [list(r) for r in sw.runs] == [list(json.loads(line)) for line in lines]
    assert sw.runs == [json.loads(line) for line in lines]
    args = ["sweep", "-q", "-j", "2", "--out", in_tmp / "cli"]
    for k, v in sets.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    code, _, err = cli(*args)
    assert code == 0, err
    for name in ("runs.jsonl", "outcomes.csv", "summary.csv", "sweep.json"):
        assert (in_tmp / "py" / name).read_bytes() == (in_tmp / "cli" / name).read_bytes(), name


def _as_written(v):
    """A typed value as the CSV writes it (Rust's shortest float form is Python's repr, less
    a whole number's ".0")."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if v != v:
            return "NaN"
        return str(int(v)) if v.is_integer() and abs(v) < 1e16 else repr(v)
    return str(v)


def _same_as_file(rows, path):
    with open(path, newline="") as f:
        written = list(csv.DictReader(f))
    assert [list(r) for r in rows] == [list(w) for w in written]
    for r, w in zip(rows, written):
        for k, v in r.items():
            if isinstance(v, float) and not v != v:
                assert v == float(w[k]), (k, v, w[k])
            else:
                assert _as_written(v) == w[k], (k, v, w[k])


def test_study_tables_are_handed_over_typed_and_equal_the_files(in_tmp):
    # The rows a sweep and a comparison return are built in Rust from the values the CSV is
    # written from: typed (counts int, rates float, empty None, varied keys as their values)
    # and field for field what the file holds.
    sw = shepherd.sweep(
        set={"sweep.vary": {"model.K1": [1.5, 2]}, "sweep.n_sheep": [5], "sweep.seeds": [1, 2],
             "sweep.controllers": ["lyapunov"], "run.t_max": 10.0},
        jobs=2, out=in_tmp / "sw", progress=False,
    )
    _same_as_file(sw.outcomes, in_tmp / "sw" / "outcomes.csv")
    assert [o["model.K1"] for o in sw.outcomes] == [1.5, 2]
    for o in sw.outcomes:
        assert type(o["runs"]) is int and type(o["success_rate"]) is float
        assert o["runs"] == 2 and o["controller"] == "lyapunov"
    cmp = shepherd.compare(
        shepherd.load(set={"run.t_max": 3.0}), integrators=["dopri5", "rk4"], tol=[1e-5],
        dts=[0.01], out=in_tmp / "cmp", rrd=False, repeats=1, progress=False,
    )
    _same_as_file(cmp.results, in_tmp / "cmp" / "results.csv")
    _same_as_file(cmp.recommendation, in_tmp / "cmp" / "recommendation.csv")
    by_method = {r["method"]: r for r in cmp.results}
    # A fixed-step cell has no tolerance, an adaptive one no step: None, not "".
    assert by_method["rk4"]["rtol"] is None and by_method["rk4"]["dt"] == 0.01
    assert by_method["dopri5"]["dt"] is None and by_method["dopri5"]["rtol"] == 1e-5


def test_the_native_modules_type_stubs_match_it():
    # mypy's stubtest compares _shepherd.pyi with the built module: every name, signature and
    # default (the stub drifted once: render_frame's and positions' went out of date).
    pytest.importorskip("mypy")
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "mypy.stubtest", "shepherd._shepherd"],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-2000:]
    # stubtest leaves out the module dunders (__version__ among them): every one the stub
    # declares must be there too (the stub once declared a __version__ the module lacked).
    import ast
    import pathlib

    import shepherd._shepherd as native
    stub = ast.parse((pathlib.Path(shepherd.__file__).parent / "_shepherd.pyi").read_text())
    declared = [n.target.id for n in stub.body
                if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)]
    assert "__version__" in declared
    assert [d for d in declared if not hasattr(native, d)] == []
    assert native.__version__ == shepherd.__version__


def test_a_summary_and_a_config_come_over_as_the_command_lines_json(in_tmp, cli):
    # Built in Rust as Python values, key for key and in the order `--json` prints them.
    exp = shepherd.load(None, {"run.t_max": 2.0})
    run = exp.run()
    code, out, err = cli("run", "--t-max", "2", "--json", "--set", "output.csv=false",
                         "--set", "output.rrd=false", "--set", "output.mcap=false", cwd=in_tmp)
    assert code == 0, err
    want = json.loads(out)
    got = dict(run.summary)
    assert list(got) == list(want)
    got, want = without_wall(got), without_wall(want)
    assert got == want
    assert all(type(got[k]) is type(want[k]) for k in want)
    assert exp.config["run"]["t_max"] == 2.0 and list(exp.config)[0] == "name"


def test_an_adaptive_sweep_from_python_stops_cells_and_says_why(in_tmp):
    sw = shepherd.sweep(
        set={"sweep.n_sheep": [4], "sweep.seeds": [1, 30], "run.t_max": 30.0},
        adaptive={"half_width": 0.3, "batch": 5},
        jobs=2, out=in_tmp / "ad", progress=False,
    )
    _same_as_file(sw.outcomes, in_tmp / "ad" / "outcomes.csv")
    assert {o["controller"] for o in sw.outcomes} == {"lyapunov", "farthest"}
    for o in sw.outcomes:
        assert o["stopped"] in ("half_width", "decide", "half_width+decide", "paired", "max_seeds")
        assert o["interval"] == "confidence sequence 95 %"
        assert o["runs"] % 5 == 0 and o["runs"] < 30 or o["stopped"] == "max_seeds"
        assert o["verdict"] in ("better", "worse", "undecided")
        assert o["success_lo"] <= o["success_rate"] <= o["success_hi"]
    assert len(sw.runs) == sum(o["runs"] for o in sw.outcomes)
    with pytest.raises(shepherd.ConfigError, match="half_width must be in"):
        shepherd.sweep(adaptive={"half_width": 0.7}, out=in_tmp / "bad", progress=False)
    assert not (in_tmp / "bad").exists()


def test_config_errors_name_the_set_entry_and_the_key(in_tmp):
    with pytest.raises(shepherd.ConfigError) as e:
        shepherd.load(set={"model.K1": "abc"})
    msg = str(e.value)
    assert msg.startswith('set entry model.K1="abc"') and "expected a number" in msg, msg
    assert "--set" not in msg and "default experiment" not in msg and "f64" not in msg
    assert e.value.key == "model.K1"
    (in_tmp / "typo.toml").write_text("[model]\ngama1 = 1.0\n")
    with pytest.raises(shepherd.ConfigError, match=r"did you mean `gamma1`") as e:
        shepherd.load(in_tmp / "typo.toml")
    assert e.value.key == "model.gama1"
    with pytest.raises(shepherd.ConfigError) as e:
        shepherd.load(set={"scenario.n_sheep": 0})
    assert e.value.key == "scenario.n_sheep"


def test_a_law_registered_again_with_replace_takes_the_name():
    # A notebook cell run twice: the second registration replaces the first only when asked.
    shepherd.register_controller("cell_law", law=lambda x_T, y, w_T, xdot_T: [0.0, 0.0])
    with pytest.raises(shepherd.ConfigError, match="already registered"):
        shepherd.register_controller("cell_law", law=lambda x_T, y, w_T, xdot_T: [1.0, 0.0])
    still = shepherd.load(set={"controller.law": "cell_law", "run.t_max": 1.0}).run(states=True)
    shepherd.register_controller("cell_law", law=lambda x_T, y, w_T, xdot_T: [1.0, 0.0],
                                 replace=True)
    moved = shepherd.load(set={"controller.law": "cell_law", "run.t_max": 1.0}).run(states=True)
    # The first law stands still, the second moves the shepherd along x at speed 1.
    assert np.allclose(still.shepherd[-1], still.shepherd[0])
    assert moved.shepherd[-1][0] - moved.shepherd[0][0] == pytest.approx(1.0, rel=1e-6)
    with pytest.raises(shepherd.ConfigError, match="built-in controller and cannot be replaced"):
        shepherd.register_controller("lyapunov", law=lambda x_T, y, w_T, xdot_T: [0.0, 0.0],
                                     replace=True)


def test_a_run_and_a_sweep_as_pandas_frames(in_tmp, monkeypatch):
    pd = pytest.importorskip("pandas")
    run = shepherd.load(set={"run.t_max": 2.0}).run(states=True)
    df = run.to_pandas()
    assert list(df.columns)[:6] == ["t", "V", "target_distance", "tracking_error",
                                    "min_pair_distance", "sliding"]
    assert len(df) == len(run.t) and np.array_equal(df["shepherd_x"].to_numpy(), run.shepherd[:, 0])
    assert isinstance(df, pd.DataFrame)
    # Without pandas: an ImportError that says what to install.
    import builtins
    real = builtins.__import__

    def no_pandas(name, *a, **k):
        if name == "pandas":
            raise ImportError("no pandas here")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match=r"pip install 'shepherding\[pandas\]'"):
        run.to_pandas()


def test_a_saved_csv_reads_back_into_the_runs_arrays_bit_for_bit(in_tmp):
    exp = shepherd.load(set={"run.t_max": 3.0, "scenario.n_sheep": 6, "output.csv_sheep": True})
    run = exp.run(out=in_tmp, csv=True, states=True)
    (path,) = [f for f in run.files if f.endswith(".csv")]
    back = shepherd.read(path)
    for k in ("t", "V", "target_distance", "tracking_error", "min_pair_distance", "sliding",
              "target", "shepherd", "sheep"):
        assert np.array_equal(getattr(back, k), getattr(run, k)), k
    assert back.summary["t_end"] == run.summary["t_end"]
    assert back.summary["rhs_evals"] == run.summary["rhs_evals"]
    # Without the sheep columns the CSV cannot give them.
    plain = shepherd.load(set={"run.t_max": 1.0}).run(out=in_tmp / "p", csv=True)
    (p,) = [f for f in plain.files if f.endswith(".csv")]
    assert shepherd.read(p).sheep is None
    (in_tmp / "other.csv").write_text("a,b\n1,2\n")
    with pytest.raises(shepherd.ConfigError, match="not a shepherd run.s CSV \(no column t, V,"):
        shepherd.read(in_tmp / "other.csv")
    with pytest.raises(shepherd.ConfigError, match="open a .rrd in Rerun"):
        shepherd.read(in_tmp / "x.rrd")


@pytest.mark.parametrize("team", [False, True])
def test_a_saved_mcap_reads_back_its_series_bit_for_bit_its_positions_in_float32_and_its_events(
        in_tmp, team):
    sets = {"run.t_max": 3.0, "scenario.n_sheep": 6, "scenario.target": 2}
    if team:
        sets.update({"scenario.n_shepherds": 2, "scenario.n_targets": 2,
                     "scenario.goals": [[0.0, 0.0], [3.0, 0.0]], "controller.law": "farthest_assigned"})
    run = shepherd.load(set=sets).run(out=in_tmp, mcap=True, states=True)
    (path,) = [f for f in run.files if f.endswith(".mcap")]
    back = shepherd.read(path)
    for k in ("t", "V", "target_distance", "tracking_error", "min_pair_distance", "sliding"):
        assert np.array_equal(getattr(back, k), getattr(run, k)), k
    # Positions: float32 as the file keeps them, every sheep in index order (the targets too).
    for k in ("sheep", "targets", "shepherds", "target", "shepherd"):
        a, b = getattr(back, k), getattr(run, k)
        assert a.shape == b.shape, k
        assert np.array_equal(a, b.astype(np.float32).astype(np.float64)), k
    for k in ("stop_reason", "events", "name", "controller", "integrator", "integrator_settings",
              "shepherd_dynamics", "n_sheep", "seed", "V_initial", "V_final", "t_end", "samples",
              "steps_accepted", "rhs_evals", "sliding_entry_time", "sliding_exits",
              "x_T_norm_final"):
        assert back.summary[k] == run.summary[k], k
    # The run's own smallest pair distances, kept in the file: the same numbers; the
    # samples' own is no smaller.
    assert back.summary["min_pair_distance"] == run.summary["min_pair_distance"]
    assert back.summary["min_pair_distance_settled"] == run.summary["min_pair_distance_settled"]
    assert back.summary["min_pair_distance_sampled"] >= run.summary["min_pair_distance"]
    assert back.summary["min_pair_distance_sampled"] == run.min_pair_distance.min()
    # The recording's provenance is the run's, less the command line.
    want = {k: v for k, v in run.summary["provenance"].items() if k != "command"}
    assert back.summary["provenance"] == want
    assert "[scenario]" in back.summary["experiment_toml"]
    (in_tmp / "junk.mcap").write_bytes(b"not an mcap")
    with pytest.raises(shepherd.ConfigError, match="not a shepherd run's MCAP"):
        shepherd.read(in_tmp / "junk.mcap")


def test_python_m_shepherd_is_the_binarys_command_line(in_tmp, cli):
    import subprocess
    import sys

    def py(*args):
        p = subprocess.run([sys.executable, "-m", "shepherd", *args], capture_output=True,
                           text=True, cwd=in_tmp)
        return p.returncode, p.stdout, p.stderr

    args = ("run", "--t-max", "2", "--json", "--no-csv", "--no-rrd", "--no-mcap")
    (c1, o1, e1), (c2, o2, e2) = cli(*args), py(*args)
    assert c1 == c2 == 0, (e1, e2)
    assert without_wall(json.loads(o1)) == without_wall(json.loads(o2))
    # The same --version (the revision), the same help, the same refusal and exit code.
    assert cli("--version")[1] == py("--version")[1]
    assert cli("sweep", "--help")[1] == py("sweep", "--help")[1]
    bad = ("run", "--set", "model.K1=abc")
    (c1, _, e1), (c2, _, e2) = cli(*bad), py(*bad)
    assert c1 == c2 == 2 and e1 == e2 and "--set model.K1" in e1
