"""The replay page: self-contained, served on localhost, and working in headless Chromium."""

from __future__ import annotations

import json
import os
import re
import threading
import time
import urllib.request
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pcrgn.bench import results
from pcrgn.cli import app
from pcrgn.runner.replay import _replay_config, path_times
from pcrgn.runner.results_report import write_report
from pcrgn.runner.run import EvalConfig, run_episode
from pcrgn.viz.replay import PLACEHOLDER, local_server
from tests.browser import Browser, find_chromium

ARTEFACTS = Path(os.environ.get("PCRGN_TEST_ARTEFACTS", "out/test-artefacts"))
"""Where the browser test leaves its screenshot for a person to look at."""
SEEK = "(() => { const r = window.pcrgnReplays[0]; r.t = %s; r.draw(); return r.stage.textContent; })()"
"""Moves the first replay to a time (a JavaScript expression) and returns the stage shown."""


@pytest.fixture(scope="module")
def results_file(world, tmp_path_factory) -> Path:
    """One baseline episode (it captures frames and is quick) saved as a results file."""
    config = EvalConfig("baseline", "easy", clock="sim", robot="free-hand")
    path = tmp_path_factory.mktemp("results") / "baseline.json"
    results.save(path, config.header(), [run_episode(config, 0, 0, world)])
    return path


@pytest.fixture(scope="module")
def page(results_file, world) -> Path:
    out = results_file.parent / "report"
    write_report([results_file], out, trajectories=False, replays=1, world=world)
    return out / "index.html"


ARM_MOTIONS = [
    {"what": "grasp:pre-grasp", "t": 10.0, "duration": 4.5, "planned": True, "penetration_m": 0.0012},
    {"what": "grasp:approach", "t": 14.5, "duration": 1.25, "planned": False, "penetration_m": 0.0},
]
ARM_REFUSALS = [{"what": "place", "t": 20.0, "x": 2.0, "y": 3.0, "yaw": 0.5, "reason": "over the spot: out of reach"}]
"""MOMA's arm in a results record: two motions, one refusal (the baseline episode's path and clock)."""


@pytest.fixture(scope="module")
def arm_page(results_file) -> Path:
    """The results file with MOMA's arm motions and a refusal in its episode, as a page (no re-run)."""
    data = json.loads(results_file.read_text())
    data["episodes"][0].update(arm_motions=ARM_MOTIONS, arm_refusals=ARM_REFUSALS)
    path = results_file.parent / "arm" / "moma.json"
    path.parent.mkdir()
    path.write_text(json.dumps(data))
    write_report([path], path.parent / "report", trajectories=False, replays=0)
    return path.parent / "report" / "index.html"


def _data(page: Path) -> dict:
    text = page.read_text()
    return json.loads(re.search(r'<script id="report-data" type="application/json">(.*?)</script>', text, re.S)[1])


def test_the_page_needs_no_network(page) -> None:
    text = page.read_text()
    assert PLACEHOLDER not in text
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)  # nothing fetched from elsewhere
    assert "<script src" not in text and "<link" not in text
    data = _data(page)
    (run,) = data["runs"]
    (episode,) = run["episodes"]
    assert episode["frames"] and all(f[2].startswith("data:image/jpeg;base64,") for f in episode["frames"])
    assert data["maps"]["scene0"]["src"].startswith("data:image/png;base64,")
    assert all(p["src"].startswith("data:image/png;base64,") for p in data["plots"])
    assert "the same scores as the results file" in episode["note"]  # sim clock: the re-run is the episode
    assert episode["timed"] and len(episode["times"]) == len(episode["path"])


def test_the_page_lists_the_arms_motions_and_refusals(arm_page, page) -> None:
    (episode,) = _data(arm_page)["runs"][0]["episodes"]
    assert episode["arm_motions"] == ARM_MOTIONS and episode["arm_refusals"] == ARM_REFUSALS
    (episode,) = _data(page)["runs"][0]["episodes"]  # the free hand
    assert episode["arm_motions"] == [] and episode["arm_refusals"] == []


def test_a_moma_run_is_replayed_with_moma() -> None:
    header = EvalConfig("oracle", robot="moma").header()
    assert _replay_config(header).robot == "moma"
    del header["robot"]  # a results file from before the arm
    assert _replay_config(header).robot == "free-hand"


MAP_LOADED = """new Promise((done) => {
  const image = window.pcrgnReplays[0].image, check = () => (image.naturalWidth ? done() : setTimeout(check, 20));
  check();
})"""
"""Resolves once the first replay's map picture is decoded (the canvas draws the map after it)."""
ARM_VIEW = """(() => {
  const r = window.pcrgnReplays[0], strip = r.root.querySelector(".arm-strip");
  r.t = 12; r.draw();
  const [u, v] = r.pixel([r.episode.arm_refusals[0].x, r.episode.arm_refusals[0].y]);
  const pixel = Array.from(r.canvas.getContext("2d").getImageData(Math.round(u), Math.round(v), 1, 1).data);
  return JSON.stringify({
    hidden: r.arm.hidden, titles: Array.from(strip.querySelectorAll(".arm-bar"), (b) => b.title),
    classes: Array.from(strip.querySelectorAll(".arm-bar"), (b) => b.className),
    refused: strip.querySelectorAll(".arm-refused").length, rows: r.arm.querySelectorAll("tbody tr").length,
    key: r.arm.textContent.includes("arm motion refused"), cursor: r.armCursor.style.left, pixel,
  });
})()"""
"""The first replay's arm strip, lists and the map's pixel at the refusal, at t = 12 s."""


@pytest.mark.skipif(find_chromium() is None, reason="headless Chromium is not installed")
def test_the_page_shows_the_arm_motions_and_crosses_out_the_refusal(arm_page) -> None:
    with Browser(find_chromium()) as browser:
        browser.open(arm_page.resolve().as_uri())
        browser.evaluate(MAP_LOADED)
        shown = json.loads(browser.evaluate(ARM_VIEW))
        assert not shown["hidden"] and shown["classes"] == ["arm-bar planned", "arm-bar straight"]
        assert shown["titles"][0] == "grasp:pre-grasp: 4.50 s from t = 10.0 s, planned, deepest contact 1.2 mm"
        assert shown["refused"] == 1 and shown["rows"] == 3 and shown["key"]
        assert shown["pixel"][:3] == [255, 16, 16]  # the cross's red, drawn over the map
        t_end = _data(arm_page)["runs"][0]["episodes"][0]["t_end"]
        assert float(shown["cursor"].rstrip("%")) == pytest.approx(100 * 12 / t_end, abs=1e-3)
        browser.screenshot(ARTEFACTS / "replay_page_arm.png")
        assert browser.errors() == []


def test_an_untimed_record_is_spread_along_its_path() -> None:
    episode = {"trajectory": [[0, 0], [1, 0], [1, 2]], "t_end": 5.0}
    assert path_times(episode) == ([0.0, 2.0, 5.0], False)  # 0.5 m/s, clamped to the end


@pytest.mark.skipif(
    find_chromium() is None,
    reason="headless Chromium is not installed (apt-get install chromium; .ci/run does), so the page is not opened",
)
def test_the_page_plays_in_headless_chromium_without_console_errors(page) -> None:
    with Browser(find_chromium()) as browser:
        browser.open(page.resolve().as_uri())
        assert browser.evaluate("window.pcrgnReplays.length") == 1
        assert browser.evaluate("window.pcrgnReplays[0].arm.hidden") is True  # the free hand: no arm strip
        browser.evaluate("document.querySelector('button.play').click()")
        first = float(browser.evaluate("document.querySelector('.replay-run').dataset.t"))
        time.sleep(1.0)
        second = float(browser.evaluate("document.querySelector('.replay-run').dataset.t"))
        assert second > first, "the replay does not advance"
        browser.evaluate("document.querySelector('button.play').click()")  # pause
        browser.evaluate(SEEK % "r.episode.frames.at(-1)[0]")
        assert browser.evaluate("document.querySelector('.camera img').src").startswith("data:image/jpeg")
        browser.screenshot(ARTEFACTS / "replay_page.png")
        assert browser.evaluate(SEEK % "r.episode.t_end") == "FINISHED"
        assert browser.errors() == []


def test_view_writes_the_page_and_serves_it_on_localhost(results_file, tmp_path, monkeypatch) -> None:
    served = {}

    def fake_server(folder: Path, port: int):
        server = local_server(folder, 0)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        url = f"http://127.0.0.1:{server.server_address[1]}/index.html"
        with urllib.request.urlopen(url, timeout=10) as response:
            served["page"] = response.read()
        server.shutdown()
        server.serve_forever = lambda: (_ for _ in ()).throw(KeyboardInterrupt)  # as Ctrl-C would
        return server

    monkeypatch.setattr("pcrgn.viz.replay.local_server", fake_server)
    result = CliRunner().invoke(app, ["view", str(results_file), "--out", str(tmp_path), "--replays", "0"])
    assert result.exit_code == 0, result.output
    assert served["page"] == (tmp_path / "index.html").read_bytes()
    assert "stopped" in result.output
