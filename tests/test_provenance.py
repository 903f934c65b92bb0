"""What a results file records of how it was made, and when a rerun resumes it: the run's
configuration, the agent's options and weights and the rules version must match; the session's
provenance (date, machine, commit, library versions) is recorded, not enforced."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from datetime import datetime
from importlib.metadata import version
from pathlib import Path

import pytest
from typer.testing import CliRunner

import pcrgn
from pcrgn.bench import results
from pcrgn.bench.rules import RULES_VERSION
from pcrgn.cli import app
from pcrgn.runner import evaluate as evaluate_module
from pcrgn.runner import provenance
from pcrgn.runner import run as run_module
from pcrgn.runner.evaluate import evaluate
from pcrgn.runner.results_report import markdown_table
from pcrgn.runner.run import EvalConfig
from tests.records import minimal_record

ROOT = Path(__file__).resolve().parent.parent
OLD_FILES = ("pcrgn_normal.json", "oracle_easy.json")
"""Results files shipped before the provenance fields (tests/data/old_results/): PCRGN's holds `weights` at the top
level, the oracle's nothing."""
PROVENANCE = {"pcrgn", "commit", "dirty", "date", "machine", "python", "mujoco", "torch", "ray"}


@pytest.fixture
def episodes_run(monkeypatch) -> list[tuple[int, int]]:
    """Episodes "run" as hand-made records, no simulation; the list of (scene, episode) run."""
    ran = []

    def record(config: EvalConfig, scene: int, episode: int) -> dict:
        ran.append((scene, episode))
        return minimal_record(scene, episode)

    monkeypatch.setattr(evaluate_module, "_episode_in_worker", record)
    return ran


def test_a_run_provenance_has_every_field_from_this_machine_and_its_packages() -> None:
    found = provenance.run_provenance()
    assert set(found) == PROVENANCE
    assert found["pcrgn"] == version("pcrgn") and found["mujoco"] == version("mujoco")
    assert found["torch"] == version("torch") and found["ray"] == version("ray")
    assert found["python"] == ".".join(map(str, sys.version_info[:3]))
    assert datetime.fromisoformat(found["date"]).utcoffset().total_seconds() == 0
    assert found["machine"]["cpu"] and found["machine"]["cores"] >= 1


def test_versions_are_read_without_importing_torch_or_mujoco() -> None:
    code = "import sys; from pcrgn.runner.provenance import run_provenance; run_provenance(); "
    code += "print(sorted({'torch', 'mujoco', 'ray'} & set(sys.modules)))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_the_commit_is_the_checkouts_and_says_whether_tracked_files_changed(monkeypatch, tmp_path) -> None:
    monkeypatch.setattr(provenance, "CHECKOUT", tmp_path)
    assert provenance.git_commit() == (None, None)  # an installed package: not a checkout
    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(tmp_path)]
    subprocess.run([*git, "init", "-q"], check=True)
    (tmp_path / "tracked.txt").write_text("a")
    subprocess.run([*git, "add", "tracked.txt"], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "first"], check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    (tmp_path / "untracked.txt").write_text("b")
    assert provenance.git_commit() == (head, False)
    (tmp_path / "tracked.txt").write_text("changed")
    assert provenance.git_commit() == (head, True)


def test_a_new_file_records_the_run_the_agent_and_the_session(episodes_run, tmp_path) -> None:
    out = tmp_path / "r.json"
    config = EvalConfig("baseline", "easy", clock="sim", detector="analytic")
    evaluate(config, [(0, 0)], out)
    data = results.read(out)  # the schema describes every field
    assert data["detector"] == "analytic" and data["segmenter"] is None and data["agent_options"] == {}
    assert data["agent_provenance"] == {}  # the analytic detector has no weights
    assert data["rules_version"] == RULES_VERSION and set(data["provenance"]) == PROVENANCE
    header = EvalConfig("baseline", "easy", clock="sim", detector="learned").header()
    assert set(header["agent_provenance"]) == {"grasp_detector"}  # its network's weights


def test_pcrgn_records_its_options_from_the_command_line(episodes_run, tmp_path) -> None:
    out = tmp_path / "r.json"
    args = ["eval", "--agent", "pcrgn", "--seeds", "0", "--clock", "sim", "--detector", "analytic"]
    options = ["--agent-option", "place_tries=4", "--agent-option", "room_pans=0.0,0.8"]
    result = CliRunner().invoke(app, [*args, *options, "--out", str(out)])
    assert result.exit_code == 0, result.output
    data = results.read(out)
    assert data["agent_options"] == {"place_tries": 4, "room_pans": [0.0, 0.8]} and episodes_run == [(0, 0)]
    assert {"segmenter", "segmenter_backend", "grasp_detector"} <= set(data["agent_provenance"])


def test_the_python_api_takes_the_same_options(episodes_run, tmp_path) -> None:
    options = {"place_tries": 4, "room_pans": (0.0, 0.8)}
    result = pcrgn.evaluate("pcrgn", seeds=[0], clock="sim", agent_options=options, out=tmp_path / "r.json")
    assert result["agent_options"] == {"place_tries": 4, "room_pans": [0.0, 0.8]} and episodes_run == [(0, 0)]
    with pytest.raises(ValueError, match="agent option place_tries must lie in"):
        pcrgn.evaluate("pcrgn", seeds=[0], clock="sim", agent_options={"place_tries": 0})
    assert episodes_run == [(0, 0)]  # refused before any episode


def test_a_rerun_with_other_options_refuses_the_file_in_one_line(episodes_run, tmp_path) -> None:
    out = tmp_path / "r.json"
    evaluate(EvalConfig("pcrgn", detector="analytic", agent_options={"place_tries": 4}), [(0, 0)], out)
    with pytest.raises(ValueError) as error:
        evaluate(EvalConfig("pcrgn", detector="analytic", agent_options={"place_tries": 5}), [(0, 1)], out)
    message = str(error.value)
    assert "holds a different run (agent_options {'place_tries': 4} (this run: {'place_tries': 5}))" in message
    assert "\n" not in message and episodes_run == [(0, 0)]
    with pytest.raises(ValueError, match=r"agent_options \{'place_tries': 4\} \(this run: \{\}\)"):
        evaluate(EvalConfig("pcrgn", detector="analytic"), [(0, 1)], out)  # the defaults are not those options


def test_a_rerun_on_another_machine_resumes_and_records_it(episodes_run, monkeypatch, tmp_path) -> None:
    out = tmp_path / "r.json"
    config = EvalConfig("oracle", clock="sim")
    evaluate(config, [(0, 0)], out)
    monkeypatch.setattr(provenance, "cpu_model", lambda: "Another CPU")
    monkeypatch.setattr(provenance, "git_commit", lambda: ("0" * 40, True))
    monkeypatch.setattr(provenance, "package_version", lambda name: "9.9")
    done = evaluate(config, [(0, 0), (0, 1)], out)
    assert episodes_run == [(0, 0), (0, 1)] and done["aggregate"]["n"] == 2
    recorded = results.read(out)["provenance"]
    assert recorded["machine"]["cpu"] == "Another CPU" and recorded["commit"] == "0" * 40
    assert recorded["mujoco"] == recorded["torch"] == "9.9"  # other library versions do not block a resume either


def test_a_rerun_under_another_rules_version_refuses_the_file(episodes_run, monkeypatch, tmp_path) -> None:
    out = tmp_path / "r.json"
    evaluate(EvalConfig("oracle", clock="sim"), [(0, 0)], out)
    monkeypatch.setattr(run_module, "RULES_VERSION", "mrgnc-2023+pcrgn-99")
    differs = f"rules_version '{RULES_VERSION}' (this run: 'mrgnc-2023+pcrgn-99')"
    with pytest.raises(ValueError, match=re.escape(differs)):
        evaluate(EvalConfig("oracle", clock="sim"), [(0, 1)], out)


@pytest.mark.parametrize("name", OLD_FILES)
def test_an_old_file_loads_validates_and_reports_but_is_not_resumed(name: str, tmp_path) -> None:
    path = ROOT / "tests" / "data" / "old_results" / name
    data = results.read(path)
    assert "provenance" not in data and data["aggregate"]["n"] == len(data["episodes"]) > 0
    assert markdown_table([data]).splitlines()[2].startswith(f"| {data['agent']} | {data['track']} |")
    copy = tmp_path / name
    copy.write_text(json.dumps(data))
    config = EvalConfig(
        data["agent"], data["track"], data["rules"], data["clock"], data["segmentation"], robot="free-hand"
    )  # an old file is the free hand's
    with pytest.raises(ValueError, match=r"holds a different run \(agent_options None") as error:
        results.load(copy, config.header())
    assert "\n" not in str(error.value)
