"""dialogue: how the robot talks with its human partner.

It confirms the scene's label and learns norms by asking a few yes/no questions per location:
question phrasing (`questions`), label normalisation (`labels`), answer parsing (`answers`),
question policies (`policies`), channels (`channels`), ground-truth tables (`truth`), JSONL
transcripts (`transcript`) and the per-location orchestration (`session`). See docs/dialogue.md.
Imports only `knowledge` (lazily, where a NormKB is needed) besides the standard library and PyYAML.
"""

from normbot.errors import DialogueError, SessionEnded

from .answers import HINT, Reply, ask_yes_no, parse_reply
from .channels import (
    CHANNELS,
    PERSON_CHANNELS,
    Channel,
    OracleChannel,
    ScriptedChannel,
    SpeechChannel,
    TerminalChannel,
    ask_via,
    make_channel,
    say_via,
)
from .checks import CheckPolicy  # registers the `check` policy (dialogue/checks.py)
from .labels import find_near_duplicate, normalise_label
from .policies import (
    DEFAULT_POLICY,
    POLICIES,
    QuestionPolicy,
    RandomPolicy,
    ScriptedPolicy,
    UncertaintyPolicy,
    make_policy,
    plan,
)
from .questions import OPERATORS, Question, SceneTurn, Topic, action_phrase
from .session import ask_doubt, ask_norms, confirm_scene
from .transcript import Transcript, read_transcript, replay
from .truth import TruthTable, TruthTableError

__all__ = [
    "CHANNELS", "DEFAULT_POLICY", "PERSON_CHANNELS", "HINT", "OPERATORS", "POLICIES", "Channel", "CheckPolicy",
    "DialogueError",
    "OracleChannel", "Question", "QuestionPolicy", "RandomPolicy", "Reply", "SceneTurn",
    "ScriptedChannel", "ScriptedPolicy", "SessionEnded", "SpeechChannel", "TerminalChannel", "Topic", "Transcript",
    "TruthTable", "TruthTableError", "UncertaintyPolicy", "action_phrase", "ask_norms", "ask_via",
    "ask_doubt", "ask_yes_no", "confirm_scene", "find_near_duplicate", "make_channel", "make_policy",
    "normalise_label", "parse_reply", "plan", "read_transcript", "replay", "say_via",
]
