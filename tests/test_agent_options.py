"""Agent options: PCRGN's config set by name, parsed by each field's type and checked against its
bounds, through the registry, the run config (as a Ray worker receives it) and the command line."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from typer.testing import CliRunner

from pcrgn.agents import accepts, make_agent, recorded_options
from pcrgn.agents.base import Agent
from pcrgn.agents.options import configured
from pcrgn.agents.pcrgn_config import DEFAULT_CONFIG, PcrgnConfig
from pcrgn.cli import app
from pcrgn.runner.run import EvalConfig


class Plain(Agent):
    """A plug-in agent: built without arguments, so it takes no options."""

    name = "plain"

    def run(self, client) -> None:
        pass


PLUG_IN = f"{__name__}:Plain"


def test_text_is_parsed_by_each_fields_type() -> None:
    text = {"room_pans": "0.0, 0.8", "place_tries": "4", "cluster": "false", "confirm_score": "0.25"}
    config = configured(DEFAULT_CONFIG, text)
    assert config.room_pans == (0.0, 0.8) and config.place_tries == 4 and config.cluster is False
    assert config.confirm_score == 0.25 and config.furniture_pans == DEFAULT_CONFIG.furniture_pans  # the rest: defaults
    as_values = configured(DEFAULT_CONFIG, {"room_pans": [0.0, 0.8], "place_tries": 4, "cluster": False})
    assert as_values.room_pans == (0.0, 0.8) and as_values.place_tries == 4 and as_values.cluster is False


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"place_tries": "4.5"}, "agent option place_tries: '4.5' is not an integer"),
        ({"place_tries": 4.0}, "agent option place_tries: 4.0 is not an integer"),
        ({"cluster": "maybe"}, "agent option cluster: 'maybe' is not true or false"),
        ({"hidden": True}, "agent option hidden: True is not a number"),
        ({"room_pans": "0.0,left"}, "agent option room_pans: 'left' is not a number"),
        ({"room_pans": []}, "agent option room_pans: [] is not one or more numbers separated by commas"),
        ({"hidden": "1.5"}, "agent option hidden must lie in [0, 1], got 1.5"),
        ({"room_pans": "0.0,3.0"}, "agent option room_pans must lie in [-2.8, 2.8] rad, got 3.0"),
        ({"place_distance": "0"}, "agent option place_distance must lie in (0, 1.5] m, got 0.0"),
        ({"confirm_distance": "nan"}, "agent option confirm_distance must lie in (0, inf) m, got nan"),
        ({"place_tries": "0"}, "agent option place_tries must lie in [1, inf), got 0"),
    ],
)
def test_a_bad_value_names_its_field_and_what_it_may_be(options: dict, message: str) -> None:
    with pytest.raises(ValueError) as error:
        configured(DEFAULT_CONFIG, options)
    assert str(error.value).startswith(message) and "\n" not in str(error.value)


def test_the_config_itself_refuses_a_value_out_of_bounds() -> None:
    with pytest.raises(ValueError, match=r"room_tilt must lie in \[-0.6, 1.3\] rad, got 1.5"):
        PcrgnConfig(room_tilt=1.5)


def test_an_unknown_option_lists_the_known_ones() -> None:
    with pytest.raises(ValueError) as error:
        make_agent("pcrgn", detector="analytic", options={"place_trys": "4"})
    message = str(error.value)
    assert message.startswith("no agent option 'place_trys'; the options are: room_pans, furniture_pans,")
    assert "place_tries" in message and "seed" in message


@pytest.mark.parametrize("name", ["oracle", "baseline", PLUG_IN])
def test_an_agent_without_options_says_so(name: str) -> None:
    with pytest.raises(ValueError, match=f"agent '{name}' takes no options; --agent-option applies to: pcrgn$"):
        make_agent(name, options={"place_tries": 4})


def test_the_registry_asks_each_factory_what_it_takes() -> None:
    assert [accepts("pcrgn", p) for p in ("segmenter", "detector", "config")] == [True, True, True]
    assert [accepts("baseline", p) for p in ("segmenter", "detector", "config")] == [False, True, False]
    assert not any(accepts(name, p) for name in ("oracle", PLUG_IN) for p in ("segmenter", "detector", "config"))
    choices = "agent 'oracle' has no choice of detector; --detector applies to: baseline, pcrgn"
    with pytest.raises(ValueError, match=choices):
        make_agent("oracle", detector="analytic")


def test_a_run_records_text_and_values_alike_and_a_worker_builds_its_agent_from_them() -> None:
    """The command line's text and the API's values give one record (so either resumes the other's
    file), and the config that crosses to a Ray worker (pickled) builds the agent with them."""
    from_text = EvalConfig("pcrgn", agent_options={"room_pans": "0.5,-0.5", "place_tries": "4"}, detector="analytic")
    from_values = EvalConfig("pcrgn", agent_options={"place_tries": 4, "room_pans": (0.5, -0.5)}, detector="analytic")
    assert from_text.agent_options == from_values.agent_options == {"place_tries": 4, "room_pans": [0.5, -0.5]}
    assert recorded_options("oracle", {}) == {} and EvalConfig("oracle").agent_options == {}
    agent = pickle.loads(pickle.dumps(from_text)).build_agent()
    assert agent.config.room_pans == (0.5, -0.5) and agent.config.place_tries == 4
    assert agent.config.hidden == DEFAULT_CONFIG.hidden


def test_the_agent_looks_around_with_the_configured_pans_and_tilt() -> None:
    agent = make_agent("pcrgn", detector="analytic", options={"room_pans": "0.5,-0.5", "room_tilt": "0.3"})
    looks: list[tuple[float, float]] = []
    agent.client = type("Head", (), {"look": staticmethod(lambda pan, tilt: looks.append((pan, tilt)))})()
    agent._observe = lambda camera: None
    agent._look_around_room()
    assert np.allclose(looks, [(0.5, 0.3), (-0.5, 0.3)])


def _one_line_error(args: list[str]) -> str:
    result = CliRunner().invoke(app, args)
    lines = result.output.strip().splitlines()
    assert result.exit_code == 2 and len(lines) == 1, (result.exit_code, result.output)
    return lines[0]


@pytest.mark.parametrize(
    ("agent", "option", "message"),
    [
        ("oracle", "place_tries=4", "agent 'oracle' takes no options; --agent-option applies to: pcrgn"),
        ("pcrgn", "place_tries", "'place_tries' is not NAME=VALUE (e.g. place_tries=4)"),
        ("pcrgn", "hidden=2", "agent option hidden must lie in [0, 1], got 2.0"),
        ("pcrgn", "tries=4", "no agent option 'tries'; the options are: room_pans,"),
    ],
)
def test_the_command_line_refuses_a_bad_agent_option_in_one_line(
    agent: str, option: str, message: str, tmp_path
) -> None:
    out = tmp_path / "run"
    args = ["eval", "--agent", agent, "--seeds", "0", "--agent-option", option, "--out", str(out / "r.json")]
    line = _one_line_error(args)
    assert line.startswith(f"Error: Invalid value for '--agent-option': {message}") and not out.exists()


def test_the_demo_refuses_a_bad_agent_option_before_writing_anything(tmp_path) -> None:
    out = tmp_path / "demo"
    line = _one_line_error(["demo", "--agent-option", "room_pans=0,9", "--out", str(out)])
    assert "room_pans must lie in [-2.8, 2.8] rad, got 9.0" in line and not out.exists()


def test_an_option_given_twice_is_refused(tmp_path) -> None:
    args = ["eval", "--agent", "pcrgn", "--seeds", "0", "--agent-option", "seed=1", "--agent-option", "seed=2"]
    assert _one_line_error([*args, "--out", str(tmp_path / "r.json")]).endswith("seed is given twice")
