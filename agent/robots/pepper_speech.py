"""Spoken answers on Pepper: ALSpeechRecognition over one question's vocabulary (PepperRobot.recognize).

Only a word of the vocabulary set for the question, at confidence >= MIN_CONFIDENCE, is taken;
anything else ends the wait with None and `robot.rejected` says what it was (the channel asks
again). Each function takes the PepperRobot and talks to NAOqi only through `robot.call`.
"""

from __future__ import annotations

import threading
import time
from typing import Any, Sequence

from normbot.errors import RobotConnectionError

from . import pepper_naoqi as naoqi
from . import pepper_safety as safety
from .pepper_client import PepperClient
from .pepper_codec import heard_answer



def recognize(robot: PepperClient, vocabulary: Sequence[str], timeout_s: float,
              min_confidence: float | None = None, stop: threading.Event | None = None) -> str | None:
    """See PepperRobot.recognize."""
    robot.rejected = None
    if stop is not None and stop.is_set():  # answered before the robot began to listen
        return None
    safety.check_safety(robot)
    threshold = robot.options.min_confidence if min_confidence is None else float(min_confidence)
    words = [str(w) for w in vocabulary]
    heard: list[str] = []
    refused: list[str] = []
    done = threading.Event()

    def on_word(value: Any) -> None:
        if done.is_set():
            return
        word, why = heard_answer(value, words, threshold)
        if word is not None:
            heard.append(word)
        else:
            refused.append(str(why))
        done.set()

    naoqi.set_vocabulary(robot, words)
    subscriber = robot.call("ALMemory", "subscriber", "WordRecognized")
    link = robot.link.connect_signal("WordRecognized", subscriber, on_word)
    robot.call("ALSpeechRecognition", "subscribe", "normbot")
    try:
        deadline = time.monotonic() + float(timeout_s)
        while not done.wait(0.05):
            if time.monotonic() >= deadline or (stop is not None and stop.is_set()):
                break
            if not robot.connected:
                raise RobotConnectionError(f"lost the connection to Pepper at {robot.qi_url} "
                                           "while listening")
    finally:
        if robot.connected:
            robot.call("ALSpeechRecognition", "unsubscribe", "normbot")
            robot.link.disconnect_signal("WordRecognized", subscriber, link)
    if stop is not None and stop.is_set():
        return None
    if refused:
        robot.rejected = refused[0]
        robot.record("heard_rejected", why=refused[0])
    return heard[0] if heard else None
