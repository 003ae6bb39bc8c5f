"""The one root exception and its specific subclasses (after networkx/exception.py).

Every error that a user can cause is a `NormbotError`; its message says what was wrong, where
(file, line, field) and what to do. The CLI prints it on one line and exits with status 2.
"""

from __future__ import annotations

from pathlib import Path


class NormbotError(Exception):
    """Root of every error normbot raises on purpose."""


class NormbotWarning(RuntimeWarning):
    """Something a user should know that did not stop the work (a damaged log tail kept aside,
    a KB that took a log of its own): the CLI prints it as one line, `normbot: warning: ...`."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C would be (agent/cli.py): whatever a Ctrl-C saves, a SIGTERM
    saves too. `received` says which one it was."""

    received = False


class DataFileError(NormbotError):
    """A data file (knowledge base, norm pack, scenario, behaviour list, truth table, threshold
    table) cannot be read or is malformed. `path`, `line` and `field` say where, when known
    (normbot/datafile.py fills them); the message says it too."""

    path: Path | None = None
    line: int | None = None
    field: str | None = None


class SchemaVersionError(DataFileError):
    """A data file has a schema_version this program does not read. What a reader raises is also
    the reader's own error (`schema_version_error`): a KB's is a `KnowledgeBaseError` too."""


class KnowledgeBaseError(NormbotError):
    """A knowledge base (or norm pack) is malformed, or a query names something unknown."""


class KnowledgeBaseFileError(KnowledgeBaseError, DataFileError):
    """A knowledge base file or norm pack cannot be read or is malformed."""


class RuleParameterError(KnowledgeBaseError, ValueError):
    """A combination rule was given a parameter it cannot use, raised by the rule's own check
    (knowledge/rules.py); the message names the rule and the parameter. A `ValueError` too, as a
    bad argument is."""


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


class ScenarioError(DataFileError):
    """A scenario (or behaviour) file is malformed, or names something that is not there."""


class StateInUseError(NormbotError):
    """A session folder (--state) is held by another running session."""


def schema_version_error(family: type[NormbotError]) -> type[SchemaVersionError]:
    """The class a reader whose errors are `family` raises for a wrong schema_version: the one
    declared as a subclass of both `SchemaVersionError` and `family` (`KnowledgeBaseSchemaError`,
    `ScenarioSchemaError`, ...: each family declares its own beside it), so that `except family`
    and `except SchemaVersionError` both catch it."""
    if issubclass(family, SchemaVersionError):
        return family
    if family is KnowledgeBaseError:
        return KnowledgeBaseSchemaError
    found = _declared(family)
    if found is None:
        raise TypeError(f"{family.__name__} has no schema-version error: declare "
                        f"`class {family.__name__.removesuffix('Error')}SchemaError(SchemaVersionError, "
                        f"{family.__name__})` beside it")
    return found


def _declared(family: type[NormbotError]) -> type[SchemaVersionError] | None:
    """The declared subclass of `SchemaVersionError` with `family` among its own bases (a data
    file reader whose family is `DataFileError` itself raises `SchemaVersionError`)."""
    if family is DataFileError:
        return SchemaVersionError
    todo = list(SchemaVersionError.__subclasses__())
    while todo:
        cls = todo.pop(0)
        if family in cls.__bases__:
            return cls
        todo.extend(cls.__subclasses__())
    return None


class KnowledgeBaseSchemaError(SchemaVersionError, KnowledgeBaseFileError):
    """A knowledge base file or norm pack has a schema_version this program does not read."""


class ScenarioSchemaError(SchemaVersionError, ScenarioError):
    """A scenario (or behaviour) file has a schema_version this program does not read."""
