"""The knowledge package's layout (issue 33): no module imports the facade back, the facade is
narrow, and each knowledge constant has one home. Static checks of the source, plus the
facade's face as a user sees it."""

import ast
from pathlib import Path

import pytest

import knowledge
from knowledge import NormKB

PACKAGE = Path(knowledge.__file__).parent
MODULES = sorted(p for p in PACKAGE.glob("*.py") if p.name != "__init__.py")


def _imports(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, module) of every import in `tree`, under TYPE_CHECKING and inside functions too,
    relative ones resolved within the package."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                base = node.module or ""
            elif node.level == 1:
                base = "knowledge" + (f".{node.module}" if node.module else "")
            else:
                base = node.module or ""
            out.append((node.lineno, base))
            out += [(node.lineno, f"{base}.{alias.name}") for alias in node.names]
    return out


def test_no_module_of_knowledge_imports_the_kb_facade_back():
    """knowledge/kb.py is the top: every other module (the package's __init__, its public face,
    aside) takes the read side, `kb.read`, or a Protocol of what it needs."""
    assert len(MODULES) > 20  # the glob found the package
    found = [f"{p.name}:{line} imports {name}" for p in MODULES if p.name != "kb.py"
             for line, name in _imports(ast.parse(p.read_text(), str(p))) if name == "knowledge.kb"]
    assert found == []


def test_the_import_check_would_see_an_import_of_kb():
    """The check above catches each way of writing it (so an empty list means something)."""
    for text in ("from .kb import NormKB", "from . import kb", "import knowledge.kb",
                 "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .kb import NormKB",
                 "def f():\n    from knowledge.kb import NormKB"):
        assert "knowledge.kb" in [name for _, name in _imports(ast.parse(text))], text


def test_free_functions_take_the_read_side_not_the_facade_parts():
    """hierarchy, operations, the snapshot, the tables, the sources report, corrections and
    priors never reach through a KB into `kb.view`, `kb.log` or `kb.vocabulary`."""
    names = ("hierarchy.py", "operations.py", "snapshot.py", "legacy.py", "table.py", "sources.py", "corrections.py",
             "prior.py", "checks.py")
    found = []
    for name in names:
        tree = ast.parse((PACKAGE / name).read_text())
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "kb"
                    and node.attr in ("view", "log", "vocabulary")):
                found.append(f"{name}:{node.lineno} kb.{node.attr}")
    assert found == []


def test_norm_kb_has_at_most_15_public_methods():
    public = [m for m in dir(NormKB) if not m.startswith("_")]
    assert len(public) <= 15, public


def test_the_read_side_answers_what_the_kb_was_asked():
    kb = NormKB()
    kb.add_answer("library", "talkQuietly", "P", False, location="library-1")
    kb.add_context("reading_room", is_a="library")
    read = kb.read
    assert read.interval("library", "talkQuietly", "P") == (0.0, 0.0)
    assert read.interval("reading_room", "talkQuietly", "P").pl == pytest.approx(0.2)  # inherited, discounted 0.8
    assert read.contexts == ["library", "reading_room"] and read.parent("reading_room") == "library"
    assert [ev.location for ev in read.evidence] == ["library-1"] and len(read) == len(kb) == 1
    kb.corrections.forget_place("library-1")
    assert read.table() == {} and kb.corrections.made()[0]["kind"] == "forget"  # the same reader sees the rebuild


def test_one_home_for_the_operators_and_the_inherit_reliability_default():
    from dialogue import questions
    from knowledge import deontic, names

    assert questions.OPERATORS is deontic.OPERATORS
    assert NormKB().inherit_reliability == names.INHERIT_RELIABILITY
    for name in ("kb.py", "checks.py"):
        assert "0.8" not in (PACKAGE / name).read_text(), name


@pytest.mark.parametrize("spec", [{"name": "paper", "weight": 0}, {"name": "dempster", "reliability": 2},
                                  {"name": "adaptive", "base_rate": 1}, {"name": "adaptive", "error_prior": 0.7}])
def test_a_rule_s_bad_parameter_is_a_kb_error_from_the_rule_s_own_check(spec):
    """Raised where the check is, in the KB's error family, with the words `kb show --rule`
    prints; not a ValueError that `make_rule` re-wraps."""
    from knowledge.rules import RULES, make_rule
    from normbot.errors import KnowledgeBaseError, RuleParameterError

    params = {k: v for k, v in spec.items() if k != "name"}
    with pytest.raises(RuleParameterError, match=f"^bad parameters for rule '{spec['name']}': ") as direct:
        RULES[spec["name"]](**params)
    with pytest.raises(KnowledgeBaseError) as made:
        make_rule(spec)
    assert type(made.value) is RuleParameterError and str(made.value) == str(direct.value)


def test_every_data_file_family_has_a_declared_schema_version_error():
    """No error class is made at run time: each reader's family has its own, declared."""
    from agent.thresholds import ThresholdsError
    from dialogue.truth import TruthTableError
    from normbot import errors

    for family in (errors.KnowledgeBaseError, errors.KnowledgeBaseFileError, errors.ScenarioError, ThresholdsError,
                   TruthTableError, errors.DataFileError):
        cls = errors.schema_version_error(family)
        assert issubclass(cls, errors.SchemaVersionError) and issubclass(cls, family)
        assert cls is errors.schema_version_error(family)
        assert cls.__module__ in (errors.__name__, family.__module__) and cls.__qualname__ in vars(
            __import__(cls.__module__, fromlist=["_"]))  # a class written in a module, not made by type()
