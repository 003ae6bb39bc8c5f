"""`--help` as a newcomer reads it: every option says what it does, and what it says is what the
code does (found in review: --policy, --seed and --default had no help; sim-pepper's said moveTo
returns False at an obstacle, which neither NAOqi nor the simulated robot does)."""

from __future__ import annotations

import re

import pytest

from agent.cli import main


def help_of(capsys: pytest.CaptureFixture[str], *command: str) -> str:
    with pytest.raises(SystemExit) as done:
        main([*command, "--help"])
    assert done.value.code == 0
    return capsys.readouterr().out


def option_help(text: str, flag: str) -> str:
    """The words argparse printed for `flag` (its help, joined into one line); "" for none."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if re.match(rf"\s+{re.escape(flag)}\b", line))
    first = re.sub(rf"^\s+{re.escape(flag)}(\s+\S+)?", "", lines[start], count=1)  # the flag and its metavar
    more = []
    for line in lines[start + 1:]:
        if not line.startswith(" " * 10) or re.match(r"\s+-", line):
            break
        more.append(line)
    return " ".join((first + " " + " ".join(more)).split())


@pytest.mark.parametrize("command", [("run",), ("eval", "questions")])
def test_policy_seed_and_default_say_what_they_do(capsys, command):
    text = help_of(capsys, *command)
    policy, seed, default = (option_help(text, flag) for flag in ("--policy", "--seed", "--default"))
    for name in ("uncertainty", "random", "check"):
        assert re.search(rf"\b{name} \(", policy), policy  # each choice explained
    assert "default uncertainty" in policy
    assert "random seed" in seed and "default 0" in seed, seed
    assert "cautious does not do it" in default and "permissive does" in default and "default cautious" in default


def test_eval_transfers_seed_says_what_it_seeds(capsys):
    seed = option_help(help_of(capsys, "eval", "transfer"), "--seed")
    assert "random seed" in seed and "default 0" in seed, seed


def test_sim_peppers_obstacle_help_says_what_its_movetos_do(capsys):
    """NAOqi 2.5's ALMotionProxy::moveTo is void: a walk an obstacle stops returns nothing and
    ALMemory raises ALMotion/MoveFailed; the simulated ALMotion does the same, and the help says so."""
    pytest.importorskip("qi")
    import agent.robots.naoqi_services as services
    from agent.robots.naoqi_life import Body
    from agent.robots.naoqi_motion import ALMotion
    from agent.robots.naoqi_serving import CallRecorder

    obstacle = option_help(help_of(capsys, "sim-pepper"), "--obstacle")
    assert "returns False" not in obstacle and "returns nothing" in obstacle and "MoveFailed" in obstacle, obstacle
    assert "returns False" not in " ".join((services.__doc__ or "").split())
    body = Body(CallRecorder(None))
    memory = services.ALMemory(body.rec)
    raised = []
    memory.emit = lambda key, value: raised.append((key, value))  # type: ignore[method-assign]
    motion = ALMotion(body.rec, 0.0, body, obstacle_m=1.0, memory=memory)
    motion.wakeUp()
    assert motion.moveTo(2.0, 0.0, 0.0) is None  # stopped at the obstacle: nothing returned
    assert raised == [("ALMotion/MoveFailed", ["Safety", 1, [pytest.approx(1.0), pytest.approx(0.0)]])]
