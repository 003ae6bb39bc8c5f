"""A JSONL transcript of every turn, enough to replay a session and audit a norm's interval.

One JSON object a line, appended and flushed as each turn happens (a crash loses at most the turn
being written). Fields of a turn:

- `t`: UTC time, ISO 8601 with milliseconds; `location`: the location id or null;
- `speaker`: "robot" or "human"; `text`: what was said;
- `question`: {"context", "action", "operator"} when the turn is about a norm question;
- `scene`: {"step", "label"} when it is about the scene turn;
- human turns to a yes/no prompt: `answer` ("yes" | "no" | "unknown", or null when not
  understood and asked again) and `understood` (false when the answer was given up on);
- the human turn that settled a norm answer: `source`, `reliability` and the knowledge base's
  `evidence_id` and `evidence_time` (set with `Transcript.annotate_last`);
- a confirmed scene label: `label` (canonical);
- `gave_up`: true on the last answer of a place's naming that the robot gave up on (no name
  confirmed in its rounds): a resumed session asks for the name afresh, it does not replay it;
- `replayed`: true on a place's naming turns that a resumed session gave back from the
  stopped one's (`naming_so_far`, dialogue.Replaying) instead of asking the person again.

`replay` adds the norm answers of a transcript to a NormKB, in order, with their locations,
sources and evidence ids, so the KB's intervals can be rebuilt and each traced back to turns.
"""

from __future__ import annotations

import json
import os
import warnings
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Callable, Iterable

from normbot.errors import DialogueError

from .questions import ANSWER_OF, Question, SceneTurn, Topic

if TYPE_CHECKING:  # pragma: no cover
    from knowledge import NormKB


def utc_now() -> str:
    """The current UTC time as ISO 8601 with milliseconds."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


class Transcript:
    """Records turns to a JSONL file (appending) and keeps them in `turns`.

    path None keeps them in memory only. fsync=True also fsyncs each line (slower; use it on a
    real robot where power may be cut). `clock` gives the time stamps (tests pass a fixed one).
    """

    def __init__(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        fsync: bool = False,
        clock: Callable[[], str] = utc_now,
    ) -> None:
        self.path = None if path is None else Path(path)
        self.fsync = fsync
        self.clock = clock
        self.turns: list[dict[str, Any]] = []  # every turn (in memory only) or the last (with a file)
        self._fh: IO[str] | None = None
        self._replayed = False  # the next human turn is a replayed one (`replaying`)
        self._created = False  # the file is new: its first `sync` syncs its folder too
        if self.path is not None:  # appended to, never read: a resumed session's start-up reads no history
            if self.path.is_dir():
                raise DialogueError(f"{self.path}: is a directory; give a transcript file path")
            self._created = not self.path.exists()
            try:
                self._fh = open(self.path, "a", encoding="utf-8")
            except OSError as exc:
                raise DialogueError(f"{self.path}: cannot open the transcript for appending: {exc}") from exc

    def record(self, speaker: str, text: str, *, about: Topic | None = None,
               location: str | None = None, **fields: Any) -> dict[str, Any]:
        """Append one turn (see the module docstring for the fields) and write it out."""
        if speaker not in ("robot", "human"):
            raise DialogueError(f"transcript speaker must be 'robot' or 'human', got {speaker!r}")
        turn: dict[str, Any] = {"t": self.clock(), "location": location, "speaker": speaker, "text": text}
        if isinstance(about, Question):
            turn["question"] = about.as_dict()
        elif isinstance(about, SceneTurn):
            turn["scene"] = {"step": about.step, "label": about.label}
        turn.update(fields)
        if speaker == "human" and self._replayed:
            turn["replayed"], self._replayed = True, False
        if self.path is not None:  # the file holds them all: memory keeps the last, whatever the session's length
            self.turns.clear()
        self.turns.append(turn)
        self._write(turn)
        return turn

    def robot(self, text: str, **kw: Any) -> dict[str, Any]:
        """Record something the robot said or asked."""
        return self.record("robot", text, **kw)

    def human(self, text: str, **kw: Any) -> dict[str, Any]:
        """Record a reply of the human."""
        return self.record("human", text, **kw)

    def annotate_last(self, **fields: Any) -> None:
        """Add fields to the last turn: written as a separate `{"annotates": "last"}` line, which
        applies to the turn written just before it (older transcripts gave the turn's index).

        Used to attach the knowledge base's evidence id to the reply that produced it.
        """
        if not self.turns:
            raise DialogueError("annotate_last on an empty transcript")
        self.turns[-1].update(fields)
        self._write({"annotates": "last", **fields})

    def replaying(self) -> None:
        """The robot's question just recorded was answered from a stopped session's turns
        (dialogue.Replaying), not asked again: it, and the reply recorded next, get `"replayed":
        true`."""
        if self.turns:
            self.annotate_last(replayed=True)
        self._replayed = True

    def _write(self, obj: dict[str, Any]) -> None:
        if self._fh is None:
            return
        self._fh.write(json.dumps(obj, ensure_ascii=False, sort_keys=True) + "\n")
        self._fh.flush()
        if self.fsync:
            os.fsync(self._fh.fileno())

    def sync(self) -> bool:
        """fsync what is written so far (a place's name, when it is given); whether there is a
        file that now holds it."""
        if self._fh is None:
            return False
        self._fh.flush()
        os.fsync(self._fh.fileno())
        if self._created:  # a new file's name, too, survives a power cut (found in review, round 46)
            from normbot.fileio import fsync_dir

            assert self.path is not None
            fsync_dir(self.path.parent if str(self.path.parent) else Path("."))
            self._created = False
        return True

    def close(self) -> None:
        """Close the file. Safe to call twice."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> "Transcript":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_transcript(path: str | os.PathLike[str], *, strict: bool = False) -> list[dict[str, Any]]:
    """The turns of a JSONL transcript, with `annotates` lines folded into their turns.

    A malformed line is a DialogueError naming the file and line, except a truncated last line
    (a crash mid-write), which is skipped with a warning unless strict=True.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise DialogueError(f"{path}: cannot read the transcript: {exc}") from exc
    turns: list[dict[str, Any]] = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            if number == len(lines) and not strict:
                warnings.warn(f"{path}:{number}: truncated last line skipped ({exc.msg})", stacklevel=2)
                continue
            raise DialogueError(f"{path}:{number}: not a JSON line ({exc.msg}); the transcript is damaged") from exc
        if not isinstance(obj, dict):
            raise DialogueError(f"{path}:{number}: a turn must be a JSON object, got {type(obj).__name__}")
        if "annotates" in obj:
            index = obj.pop("annotates")
            if index == "last" and turns:
                index = len(turns) - 1
            if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(turns):
                raise DialogueError(f"{path}:{number}: annotates turn {index!r}, which does not exist")
            turns[index].update(obj)
            continue
        for key in ("t", "speaker", "text"):
            if key not in obj:
                raise DialogueError(f"{path}:{number}: turn without {key!r}")
        turns.append(obj)
    return turns


#: How much of a transcript's end `settled_label` reads: a place's naming turns and their notes.
TAIL_BYTES = 64 * 1024


def tail_turns(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The turns in the last TAIL_BYTES of a transcript, with their `annotates` lines applied: a
    cut first line and a truncated last one (a crash mid-write) are left out. Reads only the
    file's end, whatever its length; [] when there is no file. `settled_label`, `naming_so_far`
    and `naming_doubts` read it, or take it read once (`turns`: a session's start, agent.loop)."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            fh.seek(max(0, size - TAIL_BYTES))
            tail = fh.read().decode("utf-8", errors="replace")
    except OSError:
        return []
    turns: list[dict[str, Any]] = []
    for line in tail.splitlines()[1 if size > TAIL_BYTES else 0:]:  # the first may be cut
        try:
            obj = json.loads(line)
        except json.JSONDecodeError:
            continue  # a truncated last line: the turn it was is not taken
        if not isinstance(obj, dict):
            continue
        if "annotates" in obj:
            if obj.get("annotates") == "last" and turns:
                turns[-1].update({k: v for k, v in obj.items() if k != "annotates"})
            continue
        turns.append(obj)
    return turns


def _naming_start(turns: list[dict[str, Any]], end: int, location: Any) -> int:
    """Where the run of `location`'s scene turns (its naming) that ends at `end` begins."""
    start = end
    while start > 0 and turns[start - 1].get("location") == location and "scene" in turns[start - 1]:
        start -= 1
    return start


def settled_label(path: str | os.PathLike[str], turns: list[dict[str, Any]] | None = None) -> tuple[str, str] | None:
    """(location, label) where the transcript ends with the person's confirmation of a place's
    name (its last human turn confirmed that label, and the robot asked nothing more about the
    name: a doubt asked and not answered is `naming_so_far`'s, found in review), else None. A session killed after that
    "yes" was taken (the page got its 200) and before the place was learned resumes with it
    instead of asking for the name again (agent.loop; found in review). Reads only the file's
    last TAIL_BYTES, whatever its length."""
    turns = tail_turns(path) if turns is None else turns
    human = [i for i, t in enumerate(turns) if t.get("speaker") == "human"]
    last = turns[human[-1]] if human else None
    if last is None or not last.get("confirmed") or not last.get("location") or not isinstance(last.get("label"), str):
        return None
    if any("scene" in t and t.get("location") == last["location"] for t in turns[human[-1] + 1:]):
        return None  # the robot asked about the name again (a doubt) and had no answer: `naming_so_far`'s
    return str(last["location"]), str(last["label"])


def naming_so_far(path: str | os.PathLike[str], turns: list[dict[str, Any]] | None = None
                  ) -> tuple[str, list[tuple[str, str]]] | None:
    """The naming a stopped session had begun and not finished: (its location, [(what the robot
    asked, what the person replied), ...] in order), where the transcript ends with one
    location's scene turns (its guess, a name, a read-back, a doubt), not with a confirmation of
    the name (that is `settled_label`'s; a doubt asked after one is this one's); else None. A session killed after the
    person's "no" to the robot's guess (the robot had asked for the name, which acknowledges the
    "no") resumes from there instead of asking about its guess again (agent.loop `_confirm`,
    dialogue.Replaying). Turns a resume replayed are left out (they copy earlier ones). Reads
    only the file's last TAIL_BYTES."""
    turns = tail_turns(path) if turns is None else turns
    location = turns[-1].get("location") if turns else None
    if not isinstance(location, str) or not location:
        return None
    start = _naming_start(turns, len(turns), location)
    given_up = [i for i in range(start, len(turns)) if turns[i].get("gave_up")]
    start = given_up[-1] + 1 if given_up else start  # a naming given up on is over: from the one after it
    naming = [t for t in turns[start:] if not t.get("replayed")]  # a resume's copies of earlier turns
    human = [t for t in naming if t.get("speaker") == "human"]
    if not human or (human[-1].get("confirmed") and naming[-1] is human[-1]):
        return None  # nothing answered (or given up on), or it ends with a name settled (`settled_label`'s)
    pairs = [(str(asked.get("text", "")), str(reply.get("text", "")))
             for asked, reply in zip(naming, naming[1:])
             if asked.get("speaker") == "robot" and reply.get("speaker") == "human"]
    return location, pairs


def naming_doubts(path: str | os.PathLike[str], turns: list[dict[str, Any]] | None = None) -> tuple[int, int]:
    """(doubt questions answered, labels taken back: those answered "no") in the naming the
    transcript's last answer ends (`settled_label`'s), a resume's replayed copies left out. A session killed after a place's
    name was confirmed and before the place was learned resumes with `settled_label`, asking
    nothing: the robot's record of the person (perception.corrections.LabelRecord) takes these
    from here, or a "no" to a doubt, acknowledged (the page had its 200), was lost, and the
    robot did not become wary (found in review, round 46). Reads only the last TAIL_BYTES."""
    turns = tail_turns(path) if turns is None else turns
    end = max((i + 1 for i, t in enumerate(turns) if t.get("speaker") == "human"), default=0)  # the last answer
    location = turns[end - 1].get("location") if end else None
    start = _naming_start(turns, end, location) if location else end
    doubts = [t for t in turns[start:end] if t.get("speaker") == "human" and not t.get("replayed")
              and (t.get("scene") or {}).get("step") == "doubt" and t.get("answer") in ANSWER_OF]
    return len(doubts), sum(1 for t in doubts if t.get("answer") == "no")


def norm_answers(turns: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The human turns that settled a norm question (answer yes/no/unknown), in order."""
    return [
        turn
        for turn in turns
        if turn.get("speaker") == "human" and "question" in turn and turn.get("answer") in ANSWER_OF
    ]


def replay(
    transcript: str | os.PathLike[str] | Iterable[dict[str, Any]], kb: "NormKB | None" = None, *,
    rule: Any = "paper",
) -> "NormKB":
    """Add every norm answer of `transcript` (a path or turns) to `kb` (a new NormKB under `rule`
    if None: pass the session's rule, e.g. "adaptive" for a `normbot run` session).

    Answers keep their location, source, reliability, evidence id and time: replaying into a
    fresh KB with the same combination rule reproduces the session's intervals, and replaying
    into the KB that recorded them adds nothing (the same evidence is not counted twice).
    """
    from knowledge import NormKB

    turns = read_transcript(transcript) if isinstance(transcript, (str, os.PathLike)) else list(transcript)
    kb = NormKB(rule) if kb is None else kb
    for turn in norm_answers(turns):
        q = turn["question"]
        kwargs: dict[str, Any] = {"location": turn.get("location"), "source": turn.get("source", "human")}
        for key, arg in (("evidence_id", "evidence_id"), ("evidence_time", "time"), ("reliability", "reliability")):
            if turn.get(key) is not None:
                kwargs[arg] = turn[key]
        kb.add_answer(q["context"], q["action"], q["operator"], ANSWER_OF[turn["answer"]], **kwargs)
    kb.refit()  # as the session did after its locations: the sources re-weighed from all the answers
    return kb
