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
from pcrgn.runner.replay import path_times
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
    config = EvalConfig("baseline", "easy", clock="sim")
    path = tmp_path_factory.mktemp("results") / "baseline.json"
    results.save(path, config.header(), [run_episode(config, 0, 0, world)])
    return path


@pytest.fixture(scope="module")
def page(results_file, world) -> Path:
    out = results_file.parent / "report"
    write_report([results_file], out, trajectories=False, replays=1, world=world)
    return out / "index.html"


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
