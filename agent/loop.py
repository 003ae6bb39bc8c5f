"""The behaviour loop: what the robot does at each location.

    capture a clip (head sweep) -> perceive (CBCL-PR: a label or unknown, with a distance) ->
    confirm the label with the human -> learn the scene (the frames are then dropped) -> save
    "learned" -> ask norm questions (policy, budget) -> decide the six actions (reasoner) -> ask
    about the planned actions still uncertain, while the budget lasts -> save "decided" ->
    execute the behaviour, only what the reasoner permits -> save "visited".

A place stopped in after its label was learned is resumed there (`Agent._resume`): not
perceived again, and the questions asked there before count against its budget. When anything
stops the session (the human leaves, Ctrl-C, a lost robot connection) whatever was learned is
saved first ("stopped"). The loop knows nothing of a simulated human: the scenario runner tells
its oracle each place's true label. A tour of places is run by `agent.session.Session`, which
tells its listeners what happens at each (`visit(..., listener=...)`).
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from dialogue import Question, ScriptedPolicy, Transcript, ask_norms, say_via
from dialogue.channels import Channel, TakesVoice
from dialogue.policies import QuestionPolicy
from dialogue.session import Replaying, ask_doubt, confirm_scene_answer
from dialogue.transcript import naming_doubts, naming_so_far, settled_label, tail_turns
from knowledge import NormKB
from knowledge.names import check_name
from normbot.errors import NormbotError
from perception.looking import SecondLook
from perception.model import GUESS_MARGIN, LearnsPlaces, SceneModel
from perception.types import CLIP_S, FeatureExtractor

from .behaviour import Outcome, Step, execute, planned_actions
from .reasoner import UNKNOWN, Decision, Status, Thresholds, decide
from .thresholds import ThresholdTable, default_thresholds
from .robots.base import LOUD_VOLUME, QUIET_VOLUME, Robot
from .state import EventLog, Progress, StateDir


@dataclass
class AgentConfig:
    budget: int = 3  # norm questions per location (the paper: at most three)
    default: str = "cautious"  # what to do with an uncertain action: cautious | permissive
    # per action (agent/thresholds.yaml), or one Thresholds for all (a scenario's settings.thresholds)
    thresholds: "Thresholds | ThresholdTable" = field(default_factory=default_thresholds)
    clip_s: float = CLIP_S  # the head sweep's length (the paper: about 20 s)
    fps: float = 2.0
    ask_uncertain: bool = True  # spend the budget's rest on planned actions still uncertain
    # more views of a place while its clip is ambiguous (perception/looking.py); None: never
    second_look: SecondLook | None = field(default_factory=SecondLook)
    doubt: bool = True  # ask once more when a name contradicts what the robot sees (issue 32)
    # with doubt, also ask once more after a "yes" to the robot's own guess when the guess was a
    # near thing (CBCLPR.doubt's guess_margin; 0 or None: never): catches a slip's "yes", at the
    # cost measured in docs/BENCHMARKS.md (issue 32); on by default
    guess_margin: float | None = GUESS_MARGIN
    max_looks: int = 2  # further looks at most (a photo tour: one more photo each, up to --max-photos)


@dataclass
class Visit:
    """One location of a tour. With no label, features or belief, the robot's camera is used."""

    id: str
    label: str | None = None  # given: no perception, no scene dialogue
    features: np.ndarray | None = None  # a precomputed clip [n, dim] (the demo)
    belief: dict[str, float] | None = None  # given perception output (action-filtering scenarios)
    confirm: bool = True  # ask the human to confirm or name the scene
    truth: str | None = None  # the true label, for a simulated human
    behaviour: list[Step] = field(default_factory=list)


@dataclass
class VisitReport:
    id: str
    prediction: str | None = None
    distance: float | None = None
    looks: int = 0  # sweeps taken of the place (1, or more after a second look)
    belief: dict[str, float] = field(default_factory=dict)
    label: str | None = None
    new_category: bool = False
    #: what the scene model made of the first look, over the known contexts (a new context's prior)
    first_look: dict[str, float] = field(default_factory=dict)
    questions: list[tuple[Question, bool | None]] = field(default_factory=list)
    decisions: dict[str, Decision] = field(default_factory=dict)
    outcomes: list[Outcome] = field(default_factory=list)
    timing_s: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id, "prediction": self.prediction, "distance": self.distance, "looks": self.looks,
            "belief": self.belief,
            "label": self.label, "new_category": self.new_category,
            "questions": [{"action": q.action, "operator": q.operator, "answer": a} for q, a in self.questions],
            "decisions": {a: d.to_dict() for a, d in self.decisions.items()},
            "outcomes": [o.to_dict() for o in self.outcomes], "timing_s": self.timing_s,
        }


class VisitListener(Protocol):
    """What a visit tells along the way (agent.session.SessionListener has these and more)."""

    def perceived(self, report: VisitReport) -> None:
        """The scene model's guess, before the person is asked."""

    def decided(self, report: VisitReport) -> None:
        """The place's decisions, before the behaviour runs."""


class _After:
    """A policy that also counts the questions asked here before a stop as asked."""

    def __init__(self, inner: QuestionPolicy, earlier: Sequence[Question]) -> None:
        self.inner, self.earlier, self.name = inner, list(earlier), getattr(inner, "name", "policy")

    def next_question(self, kb: NormKB, context: str, *, asked: Sequence[Question],
                      planned: Sequence[str] = ()) -> Question | None:
        return self.inner.next_question(kb, context, asked=[*self.earlier, *asked], planned=planned)


class Agent:
    """Runs locations one after another on a robot, talking through a dialogue channel.

    Every part is a Protocol (`Robot`, `Channel`, `QuestionPolicy`, `SceneModel`,
    `FeatureExtractor`); the channel's optional ability (`TakesVoice`) is resolved here, once.
    Build one with `agent.factory.build_agent` unless a test needs its parts by hand."""

    def __init__(self, robot: Robot, channel: Channel, kb: NormKB, policy: QuestionPolicy, *,
                 model: SceneModel | None = None, extractor: FeatureExtractor | None = None,
                 config: AgentConfig | None = None, state: StateDir | None = None, tour: set[str] | None = None,
                 events: EventLog | None = None, transcript: Transcript | None = None,
                 notify: Callable[[str], None] | None = None) -> None:
        self.robot, self.channel, self.kb, self.policy = robot, channel, kb, policy
        self.notify = notify or (lambda text: print(f"  {text}", file=sys.stderr))
        self.model, self.extractor = model, extractor
        # a model that keeps places by id, and doubts a name that contradicts what it sees
        self._places: LearnsPlaces | None = model if isinstance(model, LearnsPlaces) else None
        self._model_unsaved = True  # a fitted model is written at the first save, then after each place it learns
        self.config = config or AgentConfig()
        self.state = state
        self.events = events or EventLog(state.events if state else None)
        self.transcript = transcript if transcript is not None else Transcript(state.transcript if state else None)
        # a place's name confirmed just before a crash, before the place was learned (the page
        # had its 200): the resumed place takes it instead of asking again (`_confirm`)
        path = self.transcript.path
        tail = tail_turns(path) if path is not None else []  # the transcript's end, read once for the three
        self._settled = settled_label(path, tail) if path is not None else None
        # and the doubts answered in that naming (asked, taken back): the label record's (`_confirm`)
        self._settled_doubts = naming_doubts(path, tail) if self._settled is not None else (0, 0)
        # or a place's naming begun and not finished (a "no" to the guess taken, the name not yet
        # given): the resumed place is given back those answers (dialogue.Replaying)
        self._naming = naming_so_far(path, tail) if path is not None else None
        # the session's progress (agent.state.Progress): the locations a previous run finished,
        # the one it stopped in once its label was confirmed and its clip learned, and every place
        # finished with this state folder; read from the folder once, written back at each save
        self.progress = state.read_progress() if state else Progress()
        from perception.corrections import LabelRecord

        # what the robot has seen of the person's scene answers (kept in the state folder's
        # session.json): once a label is taken back, it doubts more (issue 32, round 38)
        self.label_record = LabelRecord(self.progress.label_answers, self.progress.labels_taken_back)
        # the ids of the tour under way: session.json keeps only those (None: every id), so it
        # does not grow with the places of earlier tours, nor with a live session's (set())
        self.tour = tour
        self._current: str | None = None
        self._listener: VisitListener | None = None  # the tour's, during a visit (Session)
        self._report: VisitReport | None = None  # the location under way (its belief sets the voice)
        self._priors_unsaved = False  # a new context began since the priors file was written
        # a robot's channel: its own words follow the speech norms of the place believed
        self.voice: TakesVoice | None = channel if isinstance(channel, TakesVoice) else None
        if self.voice is not None:
            self.voice.set_voice(self.speech_volume)

    @property
    def done(self) -> list[str]:
        """The ids of the tour's places done (the progress's)."""
        return self.progress.done

    @property
    def places(self) -> int:
        """Every place finished with this state folder (the progress's)."""
        return self.progress.places

    def speech_volume(self) -> float:
        """How loud the robot says its own words here (questions, notices): LOUD_VOLUME only
        where talkLoudly is known to be allowed (or required) in the believed context, else
        QUIET_VOLUME; quiet too before the place is known."""
        belief = self._report.belief if self._report is not None else {}
        if not belief or "talkLoudly" not in self.kb.read.actions:
            return QUIET_VOLUME
        loud = self._decide(belief)["talkLoudly"]
        known = loud.permitted and loud.status in (Status.ALLOWED, Status.REQUIRED)
        return LOUD_VOLUME if known else QUIET_VOLUME

    # -- one location ---------------------------------------------------------------------------
    def visit(self, visit: Visit, *, policy: QuestionPolicy | None = None,
              listener: VisitListener | None = None) -> VisitReport:
        """One location, step by step; each step that changes what is known ends with its save.

        resume (a place stopped in after its label was learned: not perceived again) or see
        (perceive, confirm, learn; save "learned") -> ask (the policy's norm questions) ->
        decide, then ask about planned actions still uncertain (save "decided") -> act (save
        "visited"). `policy`: this place's question policy instead of the agent's (a scenario's
        scripted questions); `listener` is told when perception has spoken (before the dialogue)
        and when the decisions are made (before the behaviour runs)."""
        self._listener = listener
        try:
            return self._visit(visit, policy)
        finally:
            self._listener = None

    def _visit(self, visit: Visit, policy: QuestionPolicy | None) -> VisitReport:
        # the id goes into every answer's record: one the KB refuses fails here, before anything
        # is asked or acknowledged, not at the first answer's write (knowledge.names.clean_name)
        check_name("location", visit.id)
        report = self._report = VisitReport(visit.id)
        self._current = visit.id
        self.events.emit("location", id=visit.id)
        resumed = self._resume(visit.id, report)
        if resumed is not None:
            label, earlier = resumed
        else:
            label, earlier = self._see(visit, report), []
            if label is not None:
                self._save("learned")
        planned = planned_actions(visit.behaviour)
        if label is not None:
            self.kb.add_context(label)
            report.questions = self._ask(visit.id, label, _After(policy if policy is not None else self.policy, earlier),
                                         budget=self.config.budget - len(earlier), planned=planned)
        report.decisions = self._decide(report.belief)
        if label is not None and self._ask_uncertain(report, label, planned, asked_before=len(earlier)):
            report.decisions = self._decide(report.belief)
        self.events.emit("decisions", id=report.id, belief=report.belief,
                         decisions={a: d.to_dict() for a, d in report.decisions.items()})
        self._save("decided")
        if self._listener is not None:
            self._listener.decided(report)
        self._act(visit, report)
        self._save("visited")
        return report

    def _resume(self, visit_id: str, report: VisitReport) -> tuple[str, list[Question]] | None:
        """The place a previous run stopped in after its label was confirmed and its clip learned:
        (its label, the questions already asked there), not perceived, confirmed or learned
        again; None for any other place."""
        resumed = self.progress.in_progress
        if not resumed or resumed.get("id") != visit_id:
            return None
        told = resumed["label"]
        # a name corrected since (`kb rename`, `kb alias` while the place was under way): its
        # answers from here on go where the scene model keeps the place (found in review)
        label = str(self._places.canonical(told)) if self._places is not None else told
        report.label = label
        report.belief = {label: 1.0}
        self.events.emit("resumed", id=visit_id, label=label)
        mark = resumed.get("log")  # where the KB's evidence ended when the label was learned
        records = self.kb.read.since((mark[0], mark[1])) if isinstance(mark, list) and len(mark) == 2 else self.kb.read.evidence
        earlier = [Question(label, e.action, e.operator) for e in records
                   if e.location == visit_id and e.context in (told, label)]
        return label, earlier

    def _see(self, visit: Visit, report: VisitReport) -> str | None:
        """Perceive the place, confirm its label with the human, learn its clip (the frames are
        then dropped); the label, or None when there is none."""
        X = self._perceive(visit, report)
        if self._listener is not None and report.prediction is not None:
            self._listener.perceived(report)
        label = self._confirm(visit, report, X)
        if label is not None and X is not None and self.model is not None:
            t0 = time.perf_counter()
            if self._places is not None:
                self._places.learn_many(X, label, place=visit.id)
            else:
                self.model.learn_many(X, label)
            self._model_unsaved = True
            report.timing_s["learn"] = time.perf_counter() - t0
            self.events.emit("learned", id=visit.id, label=label, frames=len(X))
        del X  # the frames are not kept
        if label is not None:
            # where the KB's evidence ends: a resume reads this location's answers from there on
            file, offset = self.kb.read.mark()
            self.progress.in_progress = {"id": visit.id, "label": label, "log": [file, offset]}
        return label

    def _ask(self, visit_id: str, label: str, policy: QuestionPolicy, *, budget: int,
             planned: Sequence[str] = ()) -> list[tuple[Question, bool | None]]:
        return ask_norms(self.channel, self.kb, label, policy, budget=max(0, budget), planned=planned,
                         location=visit_id, transcript=self.transcript)

    def _ask_uncertain(self, report: VisitReport, label: str, planned: Sequence[str], *, asked_before: int) -> bool:
        """While the budget lasts, ask whether the planned actions still uncertain are allowed
        (the questions go into the report); whether anything was asked."""
        left = self.config.budget - asked_before - len(report.questions)
        unsure = [a for a in planned if report.decisions[a].status is Status.UNCERTAIN]
        if not (self.config.ask_uncertain and left > 0 and unsure):
            return False
        asked = {q.action for q, _ in report.questions if q.operator in ("P", "F")}
        follow = self._ask(report.id, label, ScriptedPolicy([Question(label, a, "P") for a in unsure if a not in asked]),
                           budget=left)
        report.questions += follow
        return bool(follow)

    def _act(self, visit: Visit, report: VisitReport) -> None:
        """Run the planned behaviour, only what the decisions permit; the place is then done."""
        report.outcomes = execute(visit.behaviour, report.decisions, self.robot, self._tell)
        for o in report.outcomes:
            kind = "executed" if o.executed else "interrupted" if o.detail.get("interrupted") else "blocked"
            self.events.emit(kind, id=visit.id, **o.to_dict())
        self.progress.finish(visit.id)

    def _perceive(self, visit: Visit, report: VisitReport) -> np.ndarray | None:
        if visit.label is not None and visit.features is None:
            report.belief = {visit.label: 1.0}
            return None
        if visit.belief is not None:
            report.belief = dict(visit.belief)
            report.first_look = {c: w for c, w in visit.belief.items() if c != UNKNOWN}
            report.prediction = max(visit.belief, key=visit.belief.get) if visit.belief else UNKNOWN
            self.events.emit("perceived", id=visit.id, belief=report.belief, given=True)
            return None
        t0 = time.perf_counter()
        if visit.features is not None:
            X = np.asarray(visit.features, dtype=np.float32)
        else:
            if self.extractor is None:
                raise NormbotError(f"location {visit.id}: no feature extractor to see with")
            self.robot.arrive(visit.id)
            X = self._look(self.robot.capture)
        report.timing_s["extract"] = time.perf_counter() - t0
        if self.model is None:
            raise NormbotError(f"location {visit.id}: no scene model to perceive with")
        t0 = time.perf_counter()
        ev = self.model.evidence(X)
        looks, look = 0, self.config.second_look
        while visit.features is None and look is not None and looks < self.config.max_looks and look.unsure(ev):
            turn = self._may_turn(ev.belief)
            more = self._look(self.robot.look_again, turn=turn)
            if len(more) == 0:  # nothing more to see here
                break
            X, looks = np.vstack([X, more]), looks + 1
            self.events.emit("looked_again", id=visit.id, distance=ev.distance, threshold=ev.threshold,
                             frames=len(more), turned=turn)
            ev = self.model.evidence(X)
        report.prediction, report.distance, report.belief = ev.prediction, ev.distance, ev.belief
        report.first_look = {str(c): float(w) for c, w in ev.belief.items() if c != UNKNOWN}
        report.looks = 1 + looks
        if report.prediction == UNKNOWN:
            report.belief = {UNKNOWN: 1.0}
        report.timing_s["predict"] = time.perf_counter() - t0
        self.events.emit("perceived", id=visit.id, prediction=report.prediction, distance=report.distance,
                         belief=report.belief, frames=len(X))
        return X

    def _look(self, take: Callable[..., Any], **kwargs: Any) -> np.ndarray:
        """The features of one head sweep (`take` is robot.capture or robot.look_again), computed
        while the frames arrive, each distinct view once (perception/clips.py)."""
        from perception.clips import ClipEmbedder

        with ClipEmbedder(self.extractor) as clip:
            take(self.config.clip_s, self.config.fps, on_frame=lambda frame: clip.add(frame.image), **kwargs)
            return clip.features()

    def _may_turn(self, belief: dict[str, float]) -> bool:
        """Whether the robot may turn in place for a second look: only where the reasoner lets
        it walk in what it believes this place to be (turning is moving; unsure: it does not)."""
        if "walk" not in self.kb.read.actions:
            return True
        return bool(self._decide(belief)["walk"].permitted)

    def _confirm(self, visit: Visit, report: VisitReport, X: np.ndarray | None = None) -> str | None:
        settled, self._settled = self._settled, None  # only the first place seen may be the one it names
        naming, self._naming = self._naming, None
        channel = self.channel
        if naming is not None and naming[0] == visit.id and visit.id not in self.progress.done:
            channel = Replaying(self.channel, naming[1], self.transcript)
        if visit.label is not None:
            report.label = visit.label
        elif visit.confirm and settled is not None and settled[0] == visit.id and visit.id not in self.progress.done:
            report.label = settled[1]  # told before the crash: not asked again, not doubted again
            asked, taken_back = self._settled_doubts  # the doubts it answered then (the record is saved with the place)
            self.label_record.answers += 1 + asked  # the answer that told it, and each doubt question
            self.label_record.taken_back += taken_back
            self.events.emit("label_resumed", id=visit.id, label=report.label)
        elif visit.confirm:
            pred = None if report.prediction in (None, UNKNOWN) else report.prediction
            # `yes`: a "yes" to the guess, not a name (even the guess's own, after a "no")
            report.label, yes = confirm_scene_answer(channel, pred, self.kb.read.contexts,
                                                     transcript=self.transcript, location=visit.id)
            self.label_record.answers += 1
            if X is not None and (not yes or self.config.guess_margin):
                report.label = self._doubt(visit, report.label, X, guess=yes, channel=channel)
            if isinstance(channel, Replaying) and channel.replayed:
                self.events.emit("naming_resumed", id=visit.id, replayed=channel.replayed)
        if report.label is not None and self._places is not None:  # a name corrected since: its class's
            report.label = str(self._places.canonical(report.label))
        if report.label is not None:
            report.new_category = report.label not in self.kb.read.contexts
            if report.new_category and self.kb.priors is not None:  # starts from the places it resembles
                self.kb.priors.begin(report.label, report.first_look)
                self._priors_unsaved = True
            report.belief = {report.label: 1.0}
            self.events.emit("label", id=visit.id, label=report.label, new=report.new_category)
        return report.label

    def _doubt(self, visit: Visit, label: str | None, X: np.ndarray, *, guess: bool = False,
               channel: Channel | None = None) -> str | None:
        """A name the person gave that contradicts strong visual evidence, or (`guess`, with
        `config.guess_margin`) a "yes" to the robot's own guess that was a near thing, is asked
        about once more (dialogue.ask_doubt); a name given after a "no" to it is doubted as any
        name (NAME_ROUNDS in all). Once the person has taken a label back (`label_record`,
        perception.corrections.LabelRecord, kept in the state folder from session to session) the guess margin widens and a label
        insisted on is asked about once more; an honest person never is. The label to learn.
        The policy is `perception.corrections.doubt_loop`, which the simulated person of `eval
        scenes --label-noise` runs too (perception/noisy.py): what is measured is what is asked."""
        if label is None or not self.config.doubt or self._places is None:
            return label
        from perception.corrections import doubt_loop

        places = self._places

        def doubted(told: Any, why: Any) -> None:
            self.events.emit("doubted", id=visit.id, label=told, looks_like=why.looks_like,
                             distance=why.distance, threshold=why.threshold)

        def ask(told: Any, why: Any, guess: bool) -> str | None:
            return ask_doubt(channel or self.channel, told, why.looks_like, self.kb.read.contexts,
                             transcript=self.transcript, location=visit.id, guess=guess)

        # the one doubt policy, the simulated person's of `eval scenes --label-noise` too
        return str(doubt_loop(label, guess=guess, record=self.label_record,
                              doubt_of=lambda told, margin: places.doubt(X, told, guess_margin=margin),
                              ask=ask, guess_margin=self.config.guess_margin, on_doubted=doubted))

    def _decide(self, belief: dict[str, float]) -> dict[str, Decision]:
        cfg = self.config
        return decide(self.kb, belief, thresholds=cfg.thresholds, default=cfg.default)

    def _tell(self, text: str, aloud: bool = True) -> None:
        if aloud:
            say_via(self.channel, text, transcript=self.transcript, location=self._current)
        else:  # the robot must be quiet here: show it, do not say it
            self.events.emit("notice", id=self._current, text=text)
            self.notify(f"(not said aloud) {text}")

    # -- saving ---------------------------------------------------------------------------------
    #: The saves of a session: after a place's label and clip are learned (a resume starts there),
    #: once its decisions are made (its answers are durable before the robot acts), once it is
    #: done, and when the session stops. The KB writes ahead (every answer is on its log, fsynced,
    #: before the robot goes on), so a place's saves write its snapshot only when due
    #: (knowledge/store.py `when_due`: in a large KB most places write none); the session's last
    #: save writes it whole.
    SAVES = ("learned", "decided", "visited", "stopped")

    def _save(self, step: str) -> None:
        """Save the KB, the model (when it learned since) and the progress, after `step` (SAVES)."""
        if self.state is None:
            return
        try:
            self._write(when_due=step != "stopped")
        except Exception as exc:
            exc.add_note(f"(while saving after the step {step!r} of location {self._current})")
            raise

    def _write(self, when_due: bool = False) -> None:
        assert self.state is not None
        self.state.hold()  # again, if a stop gave the folder back and the session goes on
        # another writer's new answers are merged, not overwritten
        taken = self.kb.save(self.state.kb, when_due=when_due)
        if taken:
            self.notify(f"{self.state.kb} was changed by another writer meanwhile: took in its {taken} new "
                        f"evidence record{'s' if taken != 1 else ''} before saving")
        if self.kb.priors is not None and self._priors_unsaved:  # a new context's first look (knowledge/prior.py)
            from knowledge.prior import sidecar

            self.kb.priors.save(sidecar(self.state.kb))
            self._priors_unsaved = False
        # the model changes only when it learns a location: rewrite it (compressed, the costly
        # part of a save) only then
        if self.model is not None and self.model.is_fitted and self._model_unsaved:
            self.model.save(self.state.model)
            self._model_unsaved = False
        if self.tour is not None:
            self.progress.done = [d for d in self.progress.done if d in self.tour]
        self.progress.label_answers, self.progress.labels_taken_back = \
            self.label_record.answers, self.label_record.taken_back
        self.state.write_progress(self.progress)

    def stop(self, close_events: bool = False) -> None:
        """Save what was learned, log that the session stopped (then close the event log if
        asked) and give the state folder's lock back, whatever fails on the way: the session
        runner (agent.session.Session) ends every session through here."""
        try:
            self._save("stopped")
        finally:
            try:
                self.events.emit("stopped", done=len(self.done))
            finally:
                if close_events:
                    self.events.close()
                if self.state is not None:
                    self.state.close()
