"""The distribution wheel (`scripts/build-wheel.sh`) where there is no Rust: built from the
release build, installed into a fresh virtual environment whose PATH has no cargo, and there
imported, run with a Python law, stepped as a Gymnasium environment and run as the
`shepherd` command, whose summary must be the cargo binary's."""

import json
import os
import shutil
import struct
import subprocess
import sys
import zipfile

import pytest

from conftest import BIN, ROOT, without_wall

# The wheel's budget (the aim; it is about 8 MB).
MAX_WHEEL_BYTES = 15_000_000

IN_VENV = r"""
import json, pathlib, sys
import numpy as np
import shepherd

here = pathlib.Path(shepherd.__file__).resolve()
assert pathlib.Path(sys.prefix).resolve() in here.parents, here

def behind(x_T, y, w_T, xdot_T):
    # Go to a point behind the target, seen from the goal (a law the package does not have).
    g = np.hypot(x_T[0], x_T[1])
    yd = (x_T[0] * (1 + 1 / g), x_T[1] * (1 + 1 / g))
    return 2.0 * (yd[0] - y[0]), 2.0 * (yd[1] - y[1])

run = shepherd.load(set={"run.t_max": 2.0}).run(controller=behind, states=False)
assert run.summary["controller"] == "behind" and run.summary["t_end"] > 0, run.summary

import gymnasium
import shepherd.gym  # registers the environments
env = gymnasium.make("shepherd/Shepherding-v0")
obs, info = env.reset(seed=3)
for _ in range(5):
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
assert env.observation_space.contains(obs) and np.isfinite(reward)
print(json.dumps({"python_law": run.summary["stop_reason"], "obs": len(obs)}))
"""


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """The wheel (its path) and a fresh venv it is installed in, with no cargo on PATH."""
    if shutil.which("maturin") is None:
        pytest.fail("maturin is missing (the README's test command installs it)")
    tmp = tmp_path_factory.mktemp("wheel")
    dist = tmp / "dist"
    p = subprocess.run([str(ROOT / "scripts" / "build-wheel.sh"), str(dist)],
                       capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    (wheel,) = dist.glob("shepherding-*.whl")
    env_dir = tmp / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(env_dir)], check=True)
    bin_dir = env_dir / "bin"
    # numpy and gymnasium from PyPI (the README's test command needs the network already).
    p = subprocess.run([str(bin_dir / "pip"), "install", "-q", "--disable-pip-version-check",
                        f"{wheel}[gym]", "gymnasium==1.4.0"], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    return wheel, bin_dir


def in_venv(bin_dir, *args, cwd=None):
    """Runs a program of the venv with its bin/ alone on PATH (no cargo, no rustc)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CARGO", "RUSTUP", "PYTHON"))}
    env["PATH"] = str(bin_dir)
    env["VIRTUAL_ENV"] = str(bin_dir.parent)
    assert shutil.which("cargo", path=env["PATH"]) is None
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env, cwd=cwd)


def test_the_wheel_is_small_stripped_abi3_and_for_old_glibc(venv):
    wheel, _ = venv
    assert wheel.stat().st_size < MAX_WHEEL_BYTES, wheel.stat().st_size
    assert "-cp39-abi3-" in wheel.name and "manylinux2014_x86_64" in wheel.name, wheel.name
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        (module,) = [n for n in names if n.endswith(".so")]
        assert z.getinfo(module).file_size < 40_000_000
        # The console script is declared: installing it gives the `shepherd` command.
        (entry,) = [n for n in names if n.endswith("entry_points.txt")]
        assert "shepherd=shepherd.__main__:main" in z.read(entry).decode().replace(" ", "")
        sections = elf_sections(z.read(module))
    # Stripped: no symbol table, no debug sections left in the module.
    assert ".text" in sections and ".dynsym" in sections, sections
    assert not [s for s in sections if s == ".symtab" or s.startswith(".debug")], sections


def elf_sections(data):
    """The section names of a 64-bit little-endian ELF file."""
    assert data[:4] == b"\x7fELF" and data[4] == 2 and data[5] == 1
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    headers = [struct.unpack_from("<IIQQQQ", data, shoff + i * shentsize) for i in range(shnum)]
    names_at = headers[shstrndx][4]
    return [data[names_at + h[0]:data.index(b"\0", names_at + h[0])].decode() for h in headers]


def test_the_package_runs_a_python_law_and_the_env_without_rust(venv, tmp_path):
    _, bin_dir = venv
    p = in_venv(bin_dir, bin_dir / "python", "-c", IN_VENV, cwd=tmp_path)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    got = json.loads(p.stdout.strip().splitlines()[-1])
    assert got["obs"] > 0 and got["python_law"], got


def test_the_wheels_command_is_the_cargo_binarys(venv, tmp_path):
    _, bin_dir = venv
    args = ("run", "--t-max", "3", "--json", "--no-csv", "--no-rrd", "--no-mcap")
    mine = in_venv(bin_dir, bin_dir / "shepherd", *args, cwd=tmp_path)
    theirs = subprocess.run([str(BIN), *args], capture_output=True, text=True, cwd=tmp_path)
    assert mine.returncode == theirs.returncode == 0, (mine.stderr, theirs.stderr)
    assert without_wall(json.loads(mine.stdout)) == without_wall(json.loads(theirs.stdout))
    # The same revision, the same refusal in one line with exit code 2, nothing written.
    version = in_venv(bin_dir, bin_dir / "shepherd", "--version")
    assert version.stdout == subprocess.run([str(BIN), "--version"], capture_output=True,
                                            text=True).stdout
    bad = in_venv(bin_dir, bin_dir / "shepherd", "run", "--set", "model.K1=abc", cwd=tmp_path)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
    assert not any(tmp_path.iterdir())
    # `python -m shepherd` is the same program.
    again = in_venv(bin_dir, bin_dir / "python", "-m", "shepherd", *args, cwd=tmp_path)
    assert without_wall(json.loads(again.stdout)) == without_wall(json.loads(mine.stdout))
