"""knowledge: norms as Dempster-Shafer interval deontic facts D_C^[bel,pl] A in a YAML graph.

Imports nothing heavy: the KB and its queries load in milliseconds.
"""

from normbot.errors import KnowledgeBaseError, SchemaVersionError, TotalConflictError

from .deontic import OPERATOR_NAMES, OPERATORS
from .ds import VACUOUS, Interval, dempster, format_interval, yager
from .kb import ACTION_DESCRIPTIONS, PEPPER_ACTIONS, Norm, NormKB
from .reader import KBReader
from .rows import Evidence
from .rules import RULES, CombinationRule, DempsterRule, PaperRule, make_rule

__all__ = [
    "ACTION_DESCRIPTIONS", "OPERATORS", "OPERATOR_NAMES", "PEPPER_ACTIONS", "RULES", "VACUOUS",
    "CombinationRule", "DempsterRule", "Evidence", "Interval", "KBReader", "KnowledgeBaseError", "Norm", "NormKB",
    "PaperRule", "SchemaVersionError", "TotalConflictError", "dempster", "format_interval", "make_rule",
    "yager",
]
