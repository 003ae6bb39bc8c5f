"""Scenarios: a tour written as YAML data (its schema: agent/scenario_schema.py), run on the
simulated robot, with expectations; failures are collected, then reported. See docs/scenarios.md.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from dialogue import ScriptedChannel, TruthTable
from dialogue.channels import KnowsScene
from knowledge import NormKB
from normbot.errors import ScenarioError

from .factory import AgentOptions, build_agent
from .loop import VisitReport
from .reasoner import Status
from .scenario_schema import REPO, SCENARIOS, SCHEMA_VERSION, Location, Scenario, load_scenario, scenes_root
from .session import Place, Session, SessionListener, scenario_places
from .state import StateDir

_STATUS_KEYS = {"allowed": Status.ALLOWED, "blocked": Status.BLOCKED, "required": Status.REQUIRED,
                "uncertain": Status.UNCERTAIN}


@dataclass
class ScenarioResult:
    scenario: Scenario
    reports: list[VisitReport]
    kb: NormKB
    failures: list[str]
    skipped: list[str] = field(default_factory=list)  # done in an earlier run with the same --state

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.scenario.name, "passed": self.passed, "failures": self.failures, "skipped": self.skipped,
                "locations": [r.to_dict() for r in self.reports],
                "norms": {op: {c: {a: list(iv) for a, iv in row.items()} for c, row in self.kb.read.table(op).items()}
                          for op in ("P", "O")}}


# -- running ------------------------------------------------------------------------------------
def _resolve_photos(sc: Scenario) -> None:
    from perception.sources import list_images

    for loc in sc.locations:
        if not loc.photo_spec:
            continue
        folder, start, count = loc.photo_spec
        if not folder.is_dir():
            raise ScenarioError(f"{sc.path}: location {loc.visit.id}: no photo folder {folder} "
                                "(set NORMBOT_SCENES to the scenes folder)")
        files = list_images(folder)
        picks = range(start, start + count)
        if picks[-1] >= len(files):
            raise ScenarioError(f"{sc.path}: location {loc.visit.id}: {folder} has only {len(files)} photos")
        loc.photos = [files[k] for k in picks]


def scenario_options(sc: Scenario, *, channel_wrap: Callable[[Any], Any] | None = None,
                     state: StateDir | None = None, notify: Callable[[str], None] | None = None) -> AgentOptions:
    """The agent a scenario describes, as the factory's options: the simulated robot in front of
    its photos (or none), its simulated human (an oracle answering from its truth table, or
    scripted replies), its policy, rule, seed and thresholds, and a scene model when it has clips
    or photos. Its photos and clips are read here (a missing one fails before anything runs)."""
    from knowledge.rules import DEFAULT_RULE  # a scenario that names no rule gets the sessions' default

    s, human = sc.settings, sc.human
    if "oracle" in human:
        channel, channel_options = "oracle", {"truth": TruthTable.load(sc.path.parent / human["oracle"]),
                                              "error_rate": float(human.get("error_rate", 0.0)),
                                              "seed": int(human.get("seed", 0))}
    else:
        channel, channel_options = "scripted", {}
    seed = int(s.get("seed", 0))
    options = AgentOptions(robot="sim", channel=channel, channel_options=channel_options, channel_wrap=channel_wrap,
                           policy=s.get("policy", "uncertainty"), seed=seed, rule=s.get("rule", DEFAULT_RULE),
                           prior=bool(s.get("prior", True)), state=state, config=sc.config, notify=notify)
    if any(loc.visit.features is not None or loc.photo_spec for loc in sc.locations):
        _perception(sc, options)
    return options


def _clips_extractor(sc: Scenario) -> str:
    """The feature space of the scenario's clips file (its .json's `extractor`), else the default."""
    from perception.extractors import DEFAULT_SPACE

    features = sc.perception.get("features")
    meta = sc.path.parent / Path(str(features)).with_suffix(".json") if features else None
    if meta is None or not meta.is_file():
        return DEFAULT_SPACE
    try:
        return str(json.loads(meta.read_text(encoding="utf-8"))["extractor"])
    except (OSError, ValueError, KeyError) as exc:
        raise ScenarioError(f"{meta}: cannot tell which extractor made {features} ({exc}); "
                            "name it under perception: {extractor: ...}") from exc


def _perception(sc: Scenario, options: AgentOptions) -> None:
    """The scene model's feature space and settings, the extractor for photos (the one that made
    the clips, else the one named), the robot's photos per place; each place's clip read."""
    p = sc.perception
    name = p.get("extractor") or _clips_extractor(sc)  # for features: the extractor that made them
    options.scene = name
    options.model_params = {"distance_threshold": p.get("distance_threshold"), "seed": options.seed}
    if sc.needs_photos:
        from perception.sources import PanSource

        _resolve_photos(sc)
        options.extractor = name
        sources = {loc.visit.id: PanSource(loc.photos, seed=k) for k, loc in enumerate(sc.locations) if loc.photos}
        options.robot_options = {"source": sources or None}
    if p.get("features"):
        try:
            clips = np.load(sc.path.parent / p["features"], allow_pickle=False)
        except (OSError, ValueError) as exc:  # absent since the check, or not an .npz of clips
            raise ScenarioError(f"{sc.path}: perception.features: cannot read {p['features']}: {exc}") from exc
        for loc in sc.locations:
            if isinstance(loc.visit.features, str):
                if loc.visit.features not in clips:
                    raise ScenarioError(f"{sc.path}: location {loc.visit.id}: no clip {loc.visit.features!r} in "
                                        f"{p['features']} (it has {', '.join(sorted(clips.files)[:6])}, ...)")
                loc.visit.features = clips[loc.visit.features].astype(np.float32)


def run_scenario(sc: Scenario, *, channel_wrap: Callable[[Any], Any] | None = None,
                 state: StateDir | None = None, listeners: Sequence[SessionListener] = (),
                 notify: Callable[[str], None] | None = None) -> ScenarioResult:
    """Run every location (agent.session.Session: its `listeners` follow it, the terminal's, the
    demo's), then check every expectation; failures are collected, not raised. What stops the
    tour before its end (Ctrl-C, a lost robot, ...) is raised once what was learned is saved."""
    options = scenario_options(sc, channel_wrap=channel_wrap, state=state, notify=notify)
    with build_agent(options) as built:
        agent, checks = built.agent, ScenarioHuman(built.human)
        result = Session(agent, [*listeners, checks]).run(scenario_places(sc.locations))
    if result.error is not None:
        raise result.error
    failures = checks.failures + check_final(sc, agent.kb)
    return ScenarioResult(sc, result.reports, agent.kb, failures, result.skipped)


class ScenarioHuman(SessionListener):
    """A scenario's simulated human and checks, as a session listener: before each place the
    human is briefed (the loop never knows the truth): the oracle is told the place's true label,
    scripted replies are queued; after it, the place's expectations are checked, and replies
    left unused are a failure. `failures` collects them."""

    def __init__(self, human: Any) -> None:
        self.scene = human if isinstance(human, KnowsScene) else None
        self.script = human if isinstance(human, ScriptedChannel) else None
        self.failures: list[str] = []

    def place_started(self, place: Place) -> None:
        loc: Location = place.data
        if self.scene is not None and loc.visit.truth:
            self.scene.set_scene(loc.visit.truth)
        if self.script is not None:
            self.script.replies.extend(loc.replies)

    def place_done(self, place: Place, report: VisitReport) -> None:
        loc: Location = place.data
        script = self.script
        if script is not None and script.replies:
            self.failures.append(f"{loc.visit.id}: {len(script.replies)} scripted replies were not used: {script.replies}")
            script.replies.clear()
        self.failures += check_location(loc, report)


# -- expectations -------------------------------------------------------------------------------
def check_location(loc: Location, report: VisitReport) -> list[str]:
    out, e, where = [], loc.expect, loc.visit.id
    if "prediction" in e and report.prediction != e["prediction"]:
        out.append(f"{where}: predicted {report.prediction!r}, expected {e['prediction']!r}")
    if "label" in e and report.label != e["label"]:
        out.append(f"{where}: label {report.label!r}, expected {e['label']!r}")
    for key, status in _STATUS_KEYS.items():
        for action in e.get(key, []):
            d = report.decisions.get(action)
            if d is None or d.status is not status:
                out.append(f"{where}: {action} is {d.status.value if d else 'missing'}, expected {key}"
                           f"{f' ({d.reason}; {d.detail})' if d else ''}")
    for key, want in (("permitted", True), ("refused", False)):
        for action in e.get(key, []):
            d = report.decisions.get(action)
            if d is None or d.permitted is not want:
                out.append(f"{where}: {action} permitted={d.permitted if d else None}, expected {want}")
    done = [o.action for o in report.outcomes if o.executed]
    if "speech" in e:
        spoken = [o.action for o in report.outcomes if o.step.kind == "speak"]
        if not spoken or any(a != e["speech"] for a in spoken):
            out.append(f"{where}: a wish to speak became {spoken}, expected {e['speech']}")
    for action in e.get("executed", []):
        if action not in done:
            out.append(f"{where}: {action} was not executed (executed: {done})")
    for action in e.get("not_executed", []):
        if action in done:
            out.append(f"{where}: {action} was executed, expected it blocked")
    if "questions" in e and len(report.questions) != int(e["questions"]):
        n = len(report.questions)
        out.append(f"{where}: asked {n} question{'' if n == 1 else 's'}, expected {e['questions']}")
    return out


def check_final(sc: Scenario, kb: NormKB) -> list[str]:
    out = []
    for item in sc.expect.get("intervals", []):
        got = kb.read.interval(item["context"], item["action"], item.get("operator", "P"))
        if not got.isclose(tuple(item["interval"]), 1e-6):
            out.append(f"final: {item.get('operator', 'P')}({item['action']}) in {item['context']} is {got}, "
                       f"expected {item['interval']}")
    table = sc.expect.get("table")
    if table is not None:
        op = sc.expect.get("table_operator", "P")
        got_table = kb.read.table(op)
        for context, row in table.items():
            for action, cell in row.items():
                if cell is None:
                    if action in got_table.get(context, {}):
                        out.append(f"final table: {action} in {context} is {got_table[context][action]}, expected -")
                elif action not in got_table.get(context, {}) or not got_table[context][action].isclose(tuple(cell), 1e-6):
                    out.append(f"final table: {action} in {context} is {got_table.get(context, {}).get(action, '-')}, "
                               f"expected {cell}")
    return out


__all__ = ["Location", "REPO", "SCENARIOS", "SCHEMA_VERSION", "Scenario", "ScenarioHuman", "ScenarioResult", "check_final",
           "check_location", "load_scenario", "run_scenario", "scenario_options", "scenes_root"]
