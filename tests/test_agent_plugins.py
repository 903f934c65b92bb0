"""Bring your own agent: `module:Class` specs, the `pcrgn.agents` entry points, `pcrgn.evaluate`
and the examples."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest
from typer.testing import CliRunner

import pcrgn
from pcrgn.agents import make_agent, plugins
from pcrgn.agents.base import Agent
from pcrgn.bench import results
from pcrgn.cli import app
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.sim.world import World

ROOT = Path(__file__).resolve().parents[1]
MINIMAL = "examples.minimal_agent:MinimalAgent"


class GivesUp(Agent):
    """Declares arrival at once: a quick, valid plug-in."""

    name = "gives-up"

    def run(self, client) -> None:
        client.declare_arrival()


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("nobody", "unknown agent 'nobody'"),
        ("no_such_module:Agent", "cannot import 'no_such_module'"),
        ("json:dumps", "not a subclass of pcrgn.agents.base.Agent"),
        ("pcrgn.agents.oracle:Missing", "has no attribute 'Missing'"),
        ("pcrgn.agents.base:Agent", "cannot construct agent"),
        (":Agent", "not of the form module:Class"),
    ],
)
def test_a_bad_agent_is_one_clear_line(name: str, message: str) -> None:
    with pytest.raises(ValueError, match=message) as error:
        make_agent(name)
    assert "\n" not in str(error.value)


def test_a_spec_builds_a_fresh_agent_each_time() -> None:
    first, second = make_agent(f"{__name__}:GivesUp"), make_agent(f"{__name__}:GivesUp")
    assert isinstance(first, GivesUp) and first is not second
    with pytest.raises(ValueError, match="no choice of segmenter"):
        make_agent(f"{__name__}:GivesUp", segmenter="learned")


def test_installed_packages_register_agents_by_name(monkeypatch) -> None:
    point = EntryPoint(name="minimal", value=MINIMAL, group=plugins.ENTRY_POINT_GROUP)
    monkeypatch.setattr(plugins, "entry_points", lambda group: [point] if group == plugins.ENTRY_POINT_GROUP else [])
    assert type(make_agent("minimal")).__name__ == "MinimalAgent"
    with pytest.raises(ValueError, match="known: oracle, baseline, pcrgn, minimal"):
        make_agent("other")


def test_a_fresh_process_builds_the_agent_from_its_spec_alone(tmp_path) -> None:
    """What a Ray worker does: only the spec string crosses, and the driver's working directory
    (where a user's module sits) is on the worker's path."""
    (tmp_path / "my_agents.py").write_text(
        "from pcrgn.agents.base import Agent\n\nclass Mine(Agent):\n    def run(self, client):\n        pass\n"
    )
    code = "from pcrgn.agents import make_agent; print(type(make_agent('my_agents:Mine')).__name__)"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "Mine"


def test_both_examples_score_an_episode(world: World) -> None:
    minimal = run_episode(EvalConfig(MINIMAL, "easy", clock="sim", robot="free-hand"), 0, 1, world)
    assert minimal["state"] == "FINISHED" and minimal["total"] > 40 and minimal["error"] is None
    own = run_episode(
        EvalConfig("examples.own_perception_agent:MyPcrgnAgent", "easy", clock="sim", robot="free-hand"), 0, 1, world
    )
    assert own["state"] == "FINISHED" and own["total"] > 80 and own["segmenter"] == "eroded-ground-truth"


def test_evaluate_returns_what_the_cli_writes(tmp_path) -> None:
    out = tmp_path / "gives_up.json"
    result = pcrgn.evaluate(GivesUp, track="search", seeds=[0], episodes=2, clock="sim", out=out)
    assert result["agent"] == f"{__name__}:GivesUp" and result["aggregate"]["n"] == 2
    assert result["episodes"] == results.read(out)["episodes"]
    again = pcrgn.evaluate(f"{__name__}:GivesUp", track="search", seeds=[0], episodes=2, clock="sim", out=out)
    assert again["episodes"] == result["episodes"]  # resumed: nothing re-run
    kept_nowhere = pcrgn.evaluate(GivesUp, track="search", seeds=[0], clock="sim")
    assert kept_nowhere["episodes"][0]["total"] == result["episodes"][0]["total"]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seeds": [0], "split": "test"}, "exactly one of seeds or split"),
        ({"seeds": [-1]}, "non-negative"),
        ({"seeds": [80, 3, 80]}, "seeds list 80 more than once"),
        ({"split": "dev"}, "unknown split"),
        ({"seeds": [0], "track": "hard"}, "unknown track"),
        ({"seeds": [0], "workers": 0}, "at least 1"),
    ],
)
def test_evaluate_refuses_bad_input_before_any_episode(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        pcrgn.evaluate(GivesUp, **kwargs)


def test_a_class_of_main_cannot_go_to_ray_workers() -> None:
    local = type("Local", (GivesUp,), {"__module__": "__main__"})
    with pytest.raises(ValueError, match="Ray workers cannot import a class of __main__"):
        pcrgn.evaluate(local, seeds=[0], workers=2)


def test_cli_scores_a_plug_in_and_refuses_a_broken_one(tmp_path) -> None:
    out = tmp_path / "r.json"
    args = ["eval", "--agent", f"{__name__}:GivesUp", "--seeds", "0", "--clock", "sim", "--track", "search"]
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["agent"] == f"{__name__}:GivesUp"
    broken = subprocess.run(
        ["pcrgn", "eval", "--agent", "json:dumps", "--seeds", "0", "--out", str(tmp_path / "b.json")],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert broken.returncode == 2 and broken.stderr.count("\n") == 1 and "not a subclass" in broken.stderr


def test_the_readme_names_example_agents_that_exist() -> None:
    """The README links the examples rather than inlining an agent: each file and spec it names is real."""
    section = (ROOT / "README.md").read_text().split("## Write your own agent")[1]
    paths, specs = set(re.findall(r"examples/\w+\.py", section)), set(re.findall(r"examples\.\w+:\w+", section))
    assert "examples/minimal_agent.py" in paths and MINIMAL in specs
    assert all((ROOT / path).is_file() for path in paths), paths
    assert all(isinstance(make_agent(spec), Agent) for spec in specs), specs
