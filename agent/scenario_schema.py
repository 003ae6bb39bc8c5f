"""A scenario file's schema: parsing and validation (the runner is agent/scenario.py).

A scenario is a tour written as YAML data, run on the simulated robot, with expectations.

See docs/scenarios.md for the format. In short::

    schema_version: 1
    name: ...
    settings: {budget: 3, default: cautious, policy: uncertainty, seed: 0, rule: paper}
    perception: {features: data/demo_clips.npz}        # or {extractor: efficientnet_lite0}
    human: {oracle: truth/places365_rooms.yaml, error_rate: 0.0, seed: 0}   # or {scripted: true}
    locations:
    - id: kitchen-1
      features: kitchen/0          # or label: kitchen | photos: {...} | belief: {kitchen: 0.7, ...}
      questions: [{action: walk, operator: P, answer: yes}]   # scripted: the robot asks exactly these
      replies: [kitchen, "yes"]    # scripted: raw replies, in order (scene turns, questions)
      behaviour: [{speak: Hello}, {walk: [1, 0, 0]}]
      expect: {prediction: unknown, blocked: [talkLoudly], allowed: [walk], speech: talkQuietly}
    expect:
      intervals: [{context: kitchen, action: walk, operator: P, interval: [1, 1]}]
"""

from __future__ import annotations

import difflib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dialogue import Question, TruthTable, parse_reply
from knowledge import PEPPER_ACTIONS
from knowledge.rows import ANSWER_TEXT
from normbot.datafile import Fields, read_data
from normbot.errors import NormbotError, ScenarioError
from perception.looking import UNKNOWN
from perception.types import CLIP_S

from .behaviour import parse_behaviour
from .loop import AgentConfig, Visit
from .reasoner import DEFAULTS, SPEECH, Thresholds
from .thresholds import default_thresholds

SCHEMA_VERSION = 1
REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"


def scenes_root() -> Path:
    """Where the shared photos are: $NORMBOT_SCENES, else ../shared/data/scenes beside the repo."""
    return Path(os.environ.get("NORMBOT_SCENES", REPO.parent / "shared" / "data" / "scenes"))


@dataclass
class Location:
    visit: Visit
    questions: list[tuple[str, str]] = field(default_factory=list)  # (action, operator), scripted
    replies: list[str] = field(default_factory=list)
    expect: dict[str, Any] = field(default_factory=dict)
    photos: list[Path] = field(default_factory=list)  # filled from `photo_spec` when the tour runs
    photo_spec: tuple[Path, int, int] | None = None  # (folder, first photo, how many)


@dataclass
class Scenario:
    name: str
    path: Path
    description: str
    settings: dict[str, Any]
    perception: dict[str, Any]
    human: dict[str, Any]
    locations: list[Location]
    expect: dict[str, Any]
    config: AgentConfig = field(default_factory=AgentConfig)

    @property
    def needs_photos(self) -> bool:
        return any(loc.photo_spec for loc in self.locations)


# -- loading ------------------------------------------------------------------------------------
def _fail(path: Path, where: str, problem: str) -> ScenarioError:
    exc = Fields(path, ScenarioError).fail(where, problem)
    assert isinstance(exc, ScenarioError)
    return exc


def _kind(path: Path, where: str, value: Any, kind: type | tuple[type, ...], what: str) -> Any:
    return Fields(path, ScenarioError).kind(where, value, kind, what)


def _strings(path: Path, where: str, value: Any) -> list[str]:
    items = _kind(path, where, value, list, "a list of names")
    for item in items:
        _kind(path, where, item, str, "a list of names")
    return items


def _config(path: Path, settings: dict[str, Any]) -> AgentConfig:
    """Every setting checked now, so a bad one is reported before the tour starts."""
    from dialogue import POLICIES
    from knowledge import RULES

    known = {"budget", "default", "policy", "rule", "seed", "thresholds", "clip_s", "fps", "ask_uncertain", "prior"}
    extra = set(settings) - known
    if extra:
        raise _fail(path, "settings", f"unknown setting(s) {', '.join(sorted(extra))}; known: {', '.join(sorted(known))}")
    for key, choices in (("default", DEFAULTS), ("policy", tuple(POLICIES)), ("rule", tuple(RULES))):
        if key in settings and settings[key] not in choices:
            raise _fail(path, f"settings.{key}", f"use one of {', '.join(choices)}, got {settings[key]!r}")
    for key in ("budget", "seed"):
        if key in settings and (not isinstance(settings[key], int) or isinstance(settings[key], bool) or settings[key] < 0):
            raise _fail(path, f"settings.{key}", f"expected a whole number >= 0, got {settings[key]!r}")
    if "prior" in settings and not isinstance(settings["prior"], bool):
        raise _fail(path, "settings.prior", f"expected true or false, got {settings['prior']!r}")
    for key in ("clip_s", "fps"):
        if key in settings and (not isinstance(settings[key], (int, float)) or not settings[key] > 0):
            raise _fail(path, f"settings.{key}", f"expected a number > 0, got {settings[key]!r}")
    thresholds = _kind(path, "settings.thresholds", settings.get("thresholds") or {}, dict, "a mapping")
    keys = ("block_pl", "allow_bel", "require_bel", "min_weight")
    unknown = [str(k) for k in thresholds if k not in keys]
    if unknown:
        near = difflib.get_close_matches(unknown[0], keys, n=1)
        hint = f"; did you mean {near[0]}?" if near else ""
        raise _fail(path, "settings.thresholds", f"unknown key(s) {', '.join(unknown)}{hint} (keys: {', '.join(keys)})")
    try:  # a scenario that sets thresholds sets them for every action; else the per-action defaults
        t = Thresholds(**thresholds) if thresholds else default_thresholds()
    except (TypeError, ValueError) as exc:
        raise _fail(path, "settings.thresholds", f"{exc} (keys: block_pl, allow_bel, require_bel, min_weight)") from exc
    return AgentConfig(budget=int(settings.get("budget", 3)), default=settings.get("default", "cautious"),
                       thresholds=t, clip_s=float(settings.get("clip_s", CLIP_S)), fps=float(settings.get("fps", 2.0)),
                       ask_uncertain=bool(settings.get("ask_uncertain", True)))


_TOP_KEYS = {"schema_version", "name", "description", "settings", "perception", "human", "locations", "expect"}
_LOCATION_KEYS = {"id", "label", "features", "belief", "photos", "confirm", "truth", "questions", "replies",
                  "behaviour", "expect"}
_HUMAN_KEYS = {"scripted", "oracle", "error_rate", "seed"}
_PERCEPTION_KEYS = {"features", "extractor", "distance_threshold"}


def _keys(path: Path, where: str, data: dict[str, Any], known: set[str]) -> None:
    Fields(path, ScenarioError).keys(where, data, known)


def _action(path: Path, where: str, value: Any) -> str:
    """One of the robot's actions (checked now: a misspelt one would fail mid-dialogue)."""
    _kind(path, where, value, str, "an action name")
    if value not in PEPPER_ACTIONS:
        raise _fail(path, where, f"unknown action {value!r}; use one of {', '.join(PEPPER_ACTIONS)}")
    return value


def _operator(path: Path, where: str, value: Any) -> str:
    if value not in ("P", "O", "F"):
        raise _fail(path, where, f"use P, O or F, got {value!r}")
    return value


def _interval(path: Path, where: str, value: Any) -> tuple[float, float]:
    """[bel, pl]: two finite numbers in [0, 1], bel <= pl (else the file is bad, not the test)."""
    if not (isinstance(value, list) and len(value) == 2 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)):
        raise _fail(path, where, f"expected [bel, pl], got {value!r}")
    bel, pl = value
    if not all(math.isfinite(x) and 0.0 <= x <= 1.0 for x in value):
        raise _fail(path, where, f"bel and pl must be numbers in [0, 1], got {value!r}")
    if bel > pl:
        raise _fail(path, where, f"needs bel <= pl, got {value!r}")
    return float(bel), float(pl)


_LIST_EXPECT = ("allowed", "blocked", "required", "uncertain", "permitted", "refused", "executed", "not_executed")
_TEXT_EXPECT = ("prediction", "label", "speech")


def _check_expect(path: Path, where: str, expect: Any) -> dict[str, Any]:
    expect = _kind(path, where, expect or {}, dict, "a mapping of expectations")
    extra = set(expect) - set(_LIST_EXPECT) - set(_TEXT_EXPECT) - {"questions"}
    if extra:
        raise _fail(path, where, f"unknown expectation(s) {', '.join(sorted(extra))}")
    for key in _LIST_EXPECT:
        if key in expect:
            for k, action in enumerate(_strings(path, f"{where}.{key}", expect[key])):
                _action(path, f"{where}.{key}[{k}]", action)
    for key in _TEXT_EXPECT:
        if key in expect:
            _kind(path, f"{where}.{key}", expect[key], str, "a name")
    if "speech" in expect and expect["speech"] not in SPEECH:
        raise _fail(path, f"{where}.speech", f"use one of {', '.join(SPEECH)}, got {expect['speech']!r}")
    if "questions" in expect:
        n = _kind(path, f"{where}.questions", expect["questions"], int, "a number of questions")
        if n < 0:
            raise _fail(path, f"{where}.questions", f"expected a number >= 0, got {n}")
    return expect


def _check_final(path: Path, expect: Any) -> dict[str, Any]:
    expect = _kind(path, "expect", expect or {}, dict, "a mapping")
    _keys(path, "expect", expect, {"intervals", "table", "table_operator"})
    for i, item in enumerate(_kind(path, "expect.intervals", expect.get("intervals") or [], list, "a list")):
        where = f"expect.intervals[{i}]"
        _kind(path, where, item, dict, "a mapping {context, action, operator, interval}")
        _keys(path, where, item, {"context", "action", "operator", "interval"})
        _kind(path, f"{where}.context", item.get("context"), str, "a name")
        _action(path, f"{where}.action", item.get("action"))
        _operator(path, f"{where}.operator", item.get("operator", "P"))
        _interval(path, f"{where}.interval", item.get("interval"))
    _operator(path, "expect.table_operator", expect.get("table_operator", "P"))
    table = _kind(path, "expect.table", expect.get("table") or {}, dict, "a mapping context -> action -> [bel, pl]")
    for context, row in table.items():
        _kind(path, f"expect.table.{context}", row, dict, "a mapping action -> [bel, pl] or null")
        for action, cell in row.items():
            _action(path, f"expect.table.{context}", action)
            if cell is not None:
                _interval(path, f"expect.table.{context}.{action}", cell)
    return expect


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """The scenario in `path`, every field checked now (a bad one is reported before the tour starts)."""
    path = Path(path)
    data = Fields(path, ScenarioError).schema(read_data(path, "scenario", ScenarioError), (SCHEMA_VERSION,))
    _keys(path, "top level", data, _TOP_KEYS)
    settings = dict(_kind(path, "settings", data.get("settings") or {}, dict, "a mapping"))
    config = _config(path, settings)
    human = dict(_kind(path, "human", data.get("human") or {"scripted": True}, dict, "a mapping"))
    _keys(path, "human", human, _HUMAN_KEYS)
    if "oracle" in human:
        _kind(path, "human.oracle", human["oracle"], str, "a truth-table file")
        rate = human.get("error_rate", 0.0)
        if not isinstance(rate, (int, float)) or isinstance(rate, bool) or not 0.0 <= rate <= 1.0:
            raise _fail(path, "human.error_rate", f"expected a number in [0, 1], got {rate!r}")
        if "seed" in human and (not isinstance(human["seed"], int) or isinstance(human["seed"], bool)):
            raise _fail(path, "human.seed", f"expected a whole number, got {human['seed']!r}")
        try:  # a bad truth table fails now, not at the first question
            TruthTable.load(path.parent / human["oracle"])
        except NormbotError as exc:
            raise _fail(path, "human.oracle", str(exc)) from exc
    perception = dict(_kind(path, "perception", data.get("perception") or {}, dict, "a mapping"))
    _keys(path, "perception", perception, _PERCEPTION_KEYS)
    raw_locations = _kind(path, "locations", data.get("locations") or [], list, "a list of locations")
    locations = [_location(path, i, raw) for i, raw in enumerate(raw_locations)]
    if not locations:
        raise _fail(path, "locations", "a scenario needs at least one location")
    clips = [(i, loc.visit.features) for i, loc in enumerate(locations) if isinstance(loc.visit.features, str)]
    if clips and not perception.get("features"):
        i, clip = clips[0]
        raise _fail(path, f"locations[{i}] ({locations[i].visit.id}).features",
                    f"the clip {clip!r} needs a clips file: add perception: {{features: FILE.npz}}")
    if perception.get("features"):
        _kind(path, "perception.features", perception["features"], str, "a file of clips (.npz)")
        if not (path.parent / perception["features"]).is_file():
            raise _fail(path, "perception.features", f"no file {path.parent / perception['features']} "
                        "(a path relative to the scenario file)")
    ids = [loc.visit.id for loc in locations]
    if len(set(ids)) != len(ids):
        raise _fail(path, "locations", f"location ids must be unique, got {ids}")
    return Scenario(str(data.get("name", path.stem)), path, str(data.get("description", "")), settings,
                    perception, human, locations, _check_final(path, data.get("expect")), config)


def _location(path: Path, i: int, raw: Any) -> Location:
    where = f"locations[{i}]"
    if not isinstance(raw, dict) or "id" not in raw:
        raise _fail(path, where, "each location is a mapping with an id")
    where = f"locations[{i}] ({raw['id']})"
    _keys(path, where, raw, _LOCATION_KEYS)
    sources = [k for k in ("label", "features", "belief", "photos") if k in raw]
    if len(sources) > 1 and sources != ["label", "features"]:
        raise _fail(path, where, f"give one of label, features, belief, photos; got {sources}")
    if not sources:
        raise _fail(path, where, "how does the robot know where it is? give one of label, features, belief, photos")
    questions, answers = [], []
    for j, q in enumerate(_kind(path, f"{where}.questions", raw.get("questions") or [], list, "a list")):
        if not isinstance(q, dict) or not isinstance(q.get("action"), str) or "answer" not in q:
            raise _fail(path, f"{where}.questions[{j}]", "needs action and answer (and an optional operator)")
        _keys(path, f"{where}.questions[{j}]", q, {"action", "operator", "answer"})
        _action(path, f"{where}.questions[{j}].action", q["action"])
        _operator(path, f"{where}.questions[{j}].operator", q.get("operator", "P"))
        questions.append((q["action"], q.get("operator", "P")))
        answer = _answer_text(q["answer"])
        if parse_reply(answer, Question(str(raw["id"]), q["action"], q.get("operator", "P"))) is None:
            # the robot would ask again and run out of scripted replies
            raise _fail(path, f"{where}.questions[{j}].answer",
                        f"{q['answer']!r} is not an answer the robot understands; use yes, no or unknown")
        answers.append(answer)
    replies = [str(r) for r in _kind(path, f"{where}.replies", raw.get("replies") or [], list, "a list")]
    photo_spec = None
    truth = raw.get("truth")
    if "photos" in raw:
        spec = _kind(path, f"{where}.photos", raw["photos"], dict, "{dataset, category, start, count}")
        try:
            folder = scenes_root() / str(spec["dataset"]) / str(spec["category"])
            start, count = int(spec.get("start", 0)), int(spec.get("count", 3))
        except (TypeError, KeyError, ValueError) as exc:
            raise _fail(path, f"{where}.photos", f"needs dataset, category (and count, start): {exc}") from exc
        if start < 0 or count < 1:
            raise _fail(path, f"{where}.photos", "start must be >= 0 and count >= 1")
        photo_spec = (folder, start, count)  # resolved when run: the folder may be absent here
        truth = truth or spec["category"]
    features = raw.get("features")
    if features is not None:
        _kind(path, f"{where}.features", features, str, "a clip name like kitchen/0")
        truth = truth or features.split("/")[0]
    belief = raw.get("belief")
    if belief is not None and (not isinstance(belief, dict) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
            for v in belief.values())):
        raise _fail(path, f"{where}.belief", "expected a mapping context -> probability (>= 0)")
    label = raw.get("label")
    if label is not None:
        _kind(path, f"{where}.label", label, str, "a context name")
        if label == UNKNOWN:
            raise _fail(path, f"{where}.label", "'unknown' is what the robot calls a place it does not know, no "
                        "place's name; for a place it does not know give belief: {unknown: 1.0}")
    visit = Visit(id=str(raw["id"]), label=label, features=features, belief=belief,
                  confirm=bool(raw.get("confirm", True)), truth=truth or label,
                  behaviour=parse_behaviour(raw.get("behaviour"), f"{where}.behaviour", path=path))
    return Location(visit, questions, replies + answers, _check_expect(path, f"{where}.expect", raw.get("expect")),
                    photo_spec=photo_spec)


def _answer_text(value: Any) -> str:
    """A scripted answer as the human would type it: YAML's true / false as the KB's yes / no
    (knowledge/rows.py), null as "I don't know", anything else as written."""
    if isinstance(value, bool):
        return ANSWER_TEXT[value]
    return "I don't know" if value is None else str(value)


__all__ = ["Location", "SCENARIOS", "SCHEMA_VERSION", "Scenario", "load_scenario", "scenes_root"]
