"""The one root exception and its specific subclasses (after networkx/exception.py).

Every error that a user can cause is a `NormbotError`; its message says what was wrong, where
(file, line, field) and what to do. The CLI prints it on one line and exits with status 2.
"""

from __future__ import annotations


class NormbotError(Exception):
    """Root of every error normbot raises on purpose."""


class KnowledgeBaseError(NormbotError):
    """A knowledge base (or norm pack) is malformed, or a query names something unknown."""


class SchemaVersionError(KnowledgeBaseError):
    """A saved file has a schema_version this program does not read."""


class TotalConflictError(NormbotError, ValueError):
    """Dempster's rule was asked to combine totally conflicting evidence (K = 1)."""


class PerceptionError(NormbotError):
    """A frame source, feature extractor or scene model failed, or was given bad input."""


class ModelFormatError(PerceptionError):
    """A saved scene model is malformed, of another version, or made for another extractor."""


class DialogueError(NormbotError):
    """A channel, question policy or transcript failed, or was given bad input."""


class SessionEnded(DialogueError):
    """The human ended the session (end of input, Ctrl-C, or no valid answer)."""


class SessionInterrupted(SessionEnded):
    """The human pressed Ctrl-C (the CLI saves, then exits 130 as for any interrupted command)."""


class RobotError(NormbotError):
    """A robot backend failed."""


class RobotConnectionError(RobotError):
    """A robot could not be reached, or the connection was lost mid-session."""


class ScenarioError(NormbotError):
    """A scenario file is malformed, or one of its expectations failed."""


class StateInUseError(NormbotError):
    """A session folder (--state) is held by another running session."""
