"""The robot's own words follow the place's speech norms (issue 10, item 5): questions and
notices are said loudly only where talkLoudly is known to be allowed, checked on the simulated
Pepper's log of ALTextToSpeech calls over a real libqi session."""

from __future__ import annotations

import pytest

from agent.behaviour import parse_behaviour
from agent.loop import Agent, AgentConfig, Visit
from agent.robots.base import LOUD_VOLUME, QUIET_VOLUME
from dialogue import ScriptedPolicy
from knowledge import NormKB


def test_pepper_asks_at_the_volume_the_place_allows(tmp_path):
    pytest.importorskip("qi")
    from agent.robots.naoqi_sim import SimPepperServer
    from agent.robots.pepper import PepperRobot
    from agent.robots.pepper_channel import PepperChannel

    replies = iter(["yes", "yes", "no", "yes"])  # kitchen: talkLoudly, walk; library: talkLoudly, talkQuietly
    speak = parse_behaviour([{"speak": "Lunch is ready!"}])
    with SimPepperServer(listen_url="tcp://127.0.0.1:0", time_scale=0.0) as server:
        robot = PepperRobot(server.url, connect_timeout_s=5.0)
        robot.setup()
        channel = PepperChannel(robot, input_fn=lambda prompt: next(replies), print_fn=lambda text: None)
        agent = Agent(robot, channel, NormKB(), ScriptedPolicy([("talkLoudly", "P"), ("walk", "P")]),
                      config=AgentConfig(budget=2, ask_uncertain=False), notify=lambda text: None)
        agent.visit(Visit("kitchen-1", label="kitchen", behaviour=speak))
        n_kitchen = len(server.log)
        agent.policy = ScriptedPolicy([("talkLoudly", "P"), ("talkQuietly", "P")])
        agent.visit(Visit("library-1", label="library", behaviour=speak))
        log = server.log
        robot.close()
    said = [(i, e["args"]["text"], e["args"]["volume"]) for i, e in enumerate(log)
            if (e["service"], e["method"]) == ("ALTextToSpeech", "say")]
    kitchen = [(text, v) for i, text, v in said if i < n_kitchen]
    library = [(text, v) for i, text, v in said if i >= n_kitchen]
    assert kitchen[0][1] == QUIET_VOLUME  # not yet known that loud talk is allowed here
    assert kitchen[1][1] == LOUD_VOLUME  # it is, now: the next question is said loudly
    assert kitchen[-1] == ("Lunch is ready!", LOUD_VOLUME)
    assert library and all(v == QUIET_VOLUME for _, v in library), library  # were 0.9 after the kitchen
