"""Shared fixtures: the repository root and the release `shepherd` binary built by
`cargo test --release` (the README's test command builds it before pytest runs)."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "shepherd"


def without_wall(summary):
    """A summary less what differs between two calls of the same run: the wall time, and the
    provenance's command line (the rest of the provenance, the build and the experiment's
    hash and seed, must agree)."""
    out = {k: v for k, v in summary.items() if k != "wall_s"}
    if "provenance" in out:
        out["provenance"] = {k: v for k, v in out["provenance"].items() if k != "command"}
    return out


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture(scope="session")
def cli():
    """Runs the command line; returns (exit code, stdout, stderr)."""
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: run `cargo build --release` (or the README's test command)")

    def run(*args, cwd=None):
        p = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, cwd=cwd)
        return p.returncode, p.stdout, p.stderr

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    """`shepherd run ... --json` with no files, as a dict."""

    def run(*args):
        code, out, err = cli("run", *args, "--json", "--no-csv", "--no-rrd", "--no-mcap")
        assert code == 0, err
        return json.loads(out)

    return run


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """Runs the test in a fresh folder (relative outputs land there)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def pytest_configure(config):
    # Plots in tests never open a window.
    os.environ.setdefault("MPLBACKEND", "Agg")
