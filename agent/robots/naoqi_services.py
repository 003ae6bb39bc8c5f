"""The NAOqi services of the simulated Pepper (see naoqi_sim.SimPepperServer).

NAOqi 2.5's method names and argument shapes, enough of each for `PepperRobot`: ALMemory,
ALTextToSpeech, ALSpeechRecognition (ALMotion: naoqi_motion.py); and NormbotSim, the simulator's own
service (the recorded calls, scripted speech). The serving itself (qi, the recorder, `@served`)
is naoqi_serving.py; the state the services share, `Body`, naoqi_life.py. Every public method
of these classes is served over qi (qi binds them all), so helpers are module functions or marked `qi.nobind`; `@served`
passes each call through the recorder's gate, which counts it and, with `freeze_after`, stops
answering (a dead Wi-Fi link: the socket stays open, nothing comes back).

They fail the way the robot does: a second setVocabulary without removeAllContext raises
NuanceContext's "modifiable_grammar" error; at most six camera subscribers per name, kept when
the client goes away; an obstacle stops a moveTo, which returns nothing (void, as NAOqi's does)
while ALMemory raises "ALMotion/MoveFailed" (naoqi_motion.py). The state they share (the head,
the stiffness, Autonomous Life, basic awareness) is one `Body`, so that no service holds another
(qi must be able to free each of them when the session closes).
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

from .motion import SPEECH_S_PER_CHAR
from .naoqi_life import Body
from .naoqi_serving import CallRecorder, qi, served

class _Subscriber:
    """What ALMemory.subscriber(key) returns: an object with a `signal`."""

    def __init__(self) -> None:
        self.signal = qi.Signal("(m)")


@served
class ALMemory:
    def __init__(self, rec: CallRecorder) -> None:
        self._rec, self._data, self._subs = rec, {}, {}
        self._lock = threading.Lock()
        self._session: Any = None  # set by SimPepperServer.start

    @qi.bind(qi.Object, (qi.String,))
    def subscriber(self, key: str) -> Any:
        # Each key's subscriber is a service of its own, returned as the session's proxy: a
        # plain Python object returned here would be leaked by qi and abort Python at exit.
        name = "NormbotSimEvent_" + "".join(c if c.isalnum() else "_" for c in key)
        with self._lock:
            if key not in self._subs:
                self._subs[key] = _Subscriber()
                self._session.registerService(name, self._subs[key])
        return self._session.service(name)

    @qi.nobind
    def attach(self, session: Any) -> None:
        """Serve each key's subscriber on `session` from now on (SimPepperServer.start)."""
        self._session = session

    @qi.nobind
    def detach(self) -> list[Any]:
        """Forget the session and the subscribers (SimPepperServer.stop); the subscribers, so
        that the server can wait until qi has dropped them."""
        with self._lock:
            subs = list(self._subs.values())
            self._subs.clear()
            self._session = None
        return subs

    @qi.bind(qi.Void, (qi.String, qi.Dynamic))
    def raiseEvent(self, key: str, value: Any) -> None:
        self.emit(key, value)

    @qi.nobind
    def emit(self, key: str, value: Any) -> None:
        """Raise `key` with `value` from inside the robot (not a client's call: not gated)."""
        self._rec.add("ALMemory", "raiseEvent", key=key, value=value)
        with self._lock:
            self._data[key] = value
            sub = self._subs.get(key)
        if sub is not None:
            sub.signal(value)

    @qi.bind(qi.Void, (qi.String, qi.Dynamic))
    def insertData(self, key: str, value: Any) -> None:
        self.put(key, value)

    @qi.nobind
    def put(self, key: str, value: Any) -> None:
        """Set `key` from inside the robot (a sensor's value; not a client's call: not gated)."""
        with self._lock:
            self._data[key] = value

    @qi.bind(qi.Dynamic, (qi.String,))
    def getData(self, key: str) -> Any:
        with self._lock:
            if key not in self._data:
                raise KeyError(f"ALMemory has no data for key {key!r}")
            return self._data[key]


#: The voices installed on the simulated Pepper (ALTextToSpeech.getAvailableLanguages).
TTS_LANGUAGES = ("English", "French", "Japanese")


@served
class ALTextToSpeech:
    """Speech. `volume` is the synthesiser's gain (NAOqi's default 1.0), applied on top of the
    master volume (ALAudioDevice)."""

    def __init__(self, rec: CallRecorder, time_scale: float, volume: float,
                 language: str = "English") -> None:
        self._rec, self._scale, self._volume, self._language = rec, time_scale, volume, language

    def say(self, text: str) -> None:
        self._rec.add("ALTextToSpeech", "say", text=text, volume=self._volume)
        time.sleep(self._scale * SPEECH_S_PER_CHAR * len(text))

    def setVolume(self, volume: float) -> None:
        if not 0.0 <= float(volume) <= 1.0:
            raise ValueError(f"volume must lie in [0, 1], got {volume}")
        self._volume = float(volume)
        self._rec.add("ALTextToSpeech", "setVolume", volume=self._volume)

    @qi.bind(qi.Float, ())
    def getVolume(self) -> float:
        return self._volume

    def setLanguage(self, language: str) -> None:
        if language not in TTS_LANGUAGES:
            raise ValueError(f"ALTextToSpeech::setLanguage: {language!r} is not installed "
                             f"(available: {', '.join(TTS_LANGUAGES)})")
        self._language = language
        self._rec.add("ALTextToSpeech", "setLanguage", language=language)

    @qi.bind(qi.List(qi.String), ())
    def getAvailableLanguages(self) -> list:
        return list(TTS_LANGUAGES)

    @qi.bind(qi.String, ())
    def getLanguage(self) -> str:
        return self._language

    def stopAll(self) -> None:
        self._rec.add("ALTextToSpeech", "stopAll")


#: The context NAOqi's Nuance engine builds from setVocabulary.
GRAMMAR_EXISTS = 'NuanceContext::addContext A grammar named "modifiable_grammar" already exists.'
#: Phrases of the grammar ALDialog runs while Autonomous Life is on (the robot's basic channel).
DIALOG_WORDS = ("hello", "hi", "bye", "what's your name", "stop")
#: What ALSpeechRecognition.getAvailableLanguages answers on the simulated Pepper.
ASR_LANGUAGES = ("English", "French", "Japanese")


@served
class ALSpeechRecognition:
    """Word spotting over a vocabulary. As on the robot (`strict`): setVocabulary builds a
    "modifiable_grammar" context, and a second one before removeAllContext raises Nuance's error;
    while the engine runs (someone subscribed, ALDialog too while Autonomous Life is on) the
    vocabulary can be changed only after pause(True)."""

    def __init__(self, rec: CallRecorder, memory: ALMemory, body: Body, strict: bool = True,
                 language: str = "English") -> None:
        self._rec, self._memory, self._body, self._strict = rec, memory, body, strict
        self._language, self._vocabulary, self._paused, self._grammar = language, [], False, False
        self._subscribers: set[str] = set()
        self._pending: list[tuple[str, float]] = []
        self._lock = threading.Lock()

    def setLanguage(self, language: str) -> None:
        if language not in ASR_LANGUAGES:
            raise ValueError(f"ALSpeechRecognition::setLanguage: {language!r} is not installed "
                             f"(available: {', '.join(ASR_LANGUAGES)})")
        self._language = language
        self._rec.add("ALSpeechRecognition", "setLanguage", language=language)

    @qi.bind(qi.String, ())
    def getLanguage(self) -> str:
        return self._language

    @qi.bind(qi.List(qi.String), ())
    def getAvailableLanguages(self) -> list:
        return list(ASR_LANGUAGES)

    @qi.bind(qi.Void, (qi.List(qi.String), qi.Bool))
    def setVocabulary(self, vocabulary: list, wordSpotting: bool) -> None:
        self._check_paused("setVocabulary")
        if self._strict and self._grammar:
            raise RuntimeError(GRAMMAR_EXISTS)
        self._vocabulary, self._grammar = list(vocabulary), True
        self._rec.add("ALSpeechRecognition", "setVocabulary", vocabulary=self._vocabulary,
                      wordSpotting=wordSpotting)

    def removeAllContext(self) -> None:
        self._check_paused("removeAllContext")
        self._vocabulary, self._grammar = [], False
        self._rec.add("ALSpeechRecognition", "removeAllContext")

    @qi.nobind
    def _check_paused(self, method: str) -> None:
        holder = "ALDialog (Autonomous Life is on)" if self._body.dialog_holds_asr else None
        with self._lock:
            running = bool(self._subscribers) or holder is not None
            who = holder or ", ".join(sorted(self._subscribers))
        if self._strict and running and not self._paused:
            raise RuntimeError(f"ALSpeechRecognition::{method}: the engine is running (used by "
                               f"{who}); call pause(True) first")

    @qi.bind(qi.Void, (qi.Bool,))
    def pause(self, paused: bool) -> None:
        self._paused = bool(paused)

    def subscribe(self, name: str) -> None:
        with self._lock:
            self._subscribers.add(name)
            pending = self._pending.pop(0) if self._pending else None
        self._rec.add("ALSpeechRecognition", "subscribe", name=name)
        if pending is not None:  # a scripted word waits for a listener: one word per subscribe
            threading.Timer(0.05, self._deliver, pending).start()

    def unsubscribe(self, name: str) -> None:
        with self._lock:
            self._subscribers.discard(name)
        self._rec.add("ALSpeechRecognition", "unsubscribe", name=name)

    @qi.nobind
    def hear(self, word: str, confidence: float) -> bool:
        """Deliver `word` now if someone listens (True), else keep it for the next subscribe."""
        with self._lock:
            if not self._subscribers:
                self._pending.append((word, confidence))
                return False
        self._deliver(word, confidence)
        return True

    @qi.nobind
    def _deliver(self, word: str, confidence: float) -> None:
        """What the engine puts in WordRecognized for `word` said (ALSpeechRecognition, 2-8:
        "the element of the list that best matches what is heard", with "an estimate of the
        probability" it was said): a word of the vocabulary as it is; with word spotting off,
        a phrase outside it comes back as the closest word of the list, its confidence scaled
        by how alike they are; while ALDialog (Autonomous Life) runs, its own grammar's phrases
        (DIALOG_WORDS) reach WordRecognized too."""
        import difflib

        said, vocabulary = word, list(self._vocabulary)
        if word not in vocabulary and vocabulary and not (self._body.dialog_holds_asr
                                                          and word.lower() in DIALOG_WORDS):
            scores = [(difflib.SequenceMatcher(None, word.lower(), v.lower()).ratio(), v) for v in vocabulary]
            likeness, word = max(scores)
            confidence = round(float(confidence) * likeness, 3)
        self._rec.add("ALSpeechRecognition", "heard", word=word, said=said, confidence=confidence,
                      inVocabulary=word in vocabulary)
        self._memory.raiseEvent("WordRecognized", [word, float(confidence)])


@served
class NormbotSim:
    """The simulator's own service: the recorded calls, and scripted speech."""

    def __init__(self, rec: CallRecorder, asr: ALSpeechRecognition) -> None:
        self._rec, self._asr = rec, asr

    @qi.bind(qi.String, ())
    def getLog(self) -> str:
        """Every recorded call as a JSON list of {t, service, method, args}."""
        with self._rec.lock:
            return json.dumps(self._rec.entries)

    def clearLog(self) -> None:
        with self._rec.lock:
            self._rec.entries.clear()

    @qi.bind(qi.Bool, (qi.String, qi.Float))
    def hear(self, word: str, confidence: float) -> bool:
        """Make the robot hear `word` (now, or at the next ALSpeechRecognition.subscribe)."""
        return self._asr.hear(word, confidence)
