"""The documents' Python examples run as written and do what their text says: the guide's
"From Python" example (docs/guide/python.md) and the README's snippet."""

import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]


def python_example() -> str:
    text = (ROOT / "docs" / "guide" / "python.md").read_text()
    section = text.split("\n## From Python\n", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    assert len(blocks) == 1, "the section has one example"
    return blocks[0]


def test_the_python_guides_example_runs(in_tmp, capsys):
    namespace: dict = {}
    exec(compile(python_example(), "docs/guide/python.md", "exec"), namespace)
    out = capsys.readouterr().out.splitlines()
    # The default run reaches the goal; both laws were swept on ten placements.
    assert out[0].startswith("target_reached ")
    assert [line.split(":")[0].strip() for line in out[1:]] == ["behind", "lyapunov"]
    assert all(line.endswith("of 10 reached") for line in out[1:])
    assert (in_tmp / "target-distance.png").stat().st_size > 10_000
    assert (in_tmp / "recordings" / "behind-sweep" / "outcomes.csv").exists()
    mine = namespace["mine"]
    assert mine.summary["controller"] == "behind"
    assert mine.target_distance[-1] < mine.target_distance[0]


def test_the_front_page_example_runs(capsys, monkeypatch):
    """The README's short tour snippet runs from the repository root as written."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 1, "the front page has one Python snippet"
    monkeypatch.chdir(ROOT)
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    out = capsys.readouterr().out.split()
    assert out[0] == "target_reached"
    assert namespace["mine"].summary["controller"] != "lyapunov"
