"""The KB's vocabulary: the actions the robot can do, the contexts it knows, and their `is_a`
hierarchy (a context inherits its parent's norms where it has none of its own)."""

from __future__ import annotations

from itertools import count

from normbot.errors import KnowledgeBaseError

from .names import check_name


_SERIALS = count()


class Vocabulary:
    """Actions (name -> description, in order), contexts (in first-seen order), `is_a` edges."""

    def __init__(self) -> None:
        self.actions: dict[str, str] = {}
        self.contexts: dict[str, None] = {}
        self.parents: dict[str, str] = {}  # child -> parent, as the KB reasons with them
        #: the edges as they were told, where a rename or alias that holds has moved some of
        #: them (`correct`); None while they are `parents` themselves
        self.told: dict[str, str] | None = None
        #: how many changes this vocabulary has had (store.py: a save writes the snapshot after one,
        #: for the evidence log cannot give back a context with no answer, an action or an edge)
        self.edits = 0
        self.serial = next(_SERIALS)  # which vocabulary this is (an id that is never reused)
        #: the contexts added since the vocabulary was last written whole (`settle`) that no
        #: evidence record has named yet, in the order they came (`named`), and whether a record
        #: named one out of that order: what the log alone cannot give back (store.head). A new
        #: place named by its answers is in their records, at its place in the order: a save of
        #: it writes no snapshot (flat in history: a 5 MB snapshot at every new place)
        self.pending: list[str] = []
        self.disordered = False

    def add_action(self, name: str, description: str = "") -> None:
        check_name("an action name", name)
        new = description or self.actions.get(name, "")
        if self.actions.get(name) != new:
            self.actions[name] = new
            self.edits += 1

    def add_context(self, name: str) -> None:
        if name not in self.contexts:
            check_name("a context name", name)
            self.contexts[name] = None
            self.pending.append(name)

    def named(self, context: str) -> None:
        """An evidence record named `context` (kb.py, as it takes the record): no longer pending
        if it was the first pending (a load from the log's tail adds it at the same place in the
        order), else the order is one the tail would not give back (`disordered`)."""
        pending = self.pending
        if pending:
            if pending[0] == context:
                del pending[0]
            elif context in pending:
                self.disordered = True

    def settle(self) -> None:
        """The vocabulary was written whole (a snapshot saved): nothing pending."""
        self.pending, self.disordered = [], False

    def set_parent(self, context: str, parent: str) -> None:
        """`context` is_a `parent`; a cycle is refused."""
        self.add_context(context)
        self.add_context(parent)
        node: str | None = parent
        while node is not None:
            if node == context:
                raise KnowledgeBaseError(f"{context} is_a {parent} would make a cycle in the hierarchy")
            node = self.parents.get(node)
        if self.parents.get(context) != parent:
            self.parents[context] = parent
            self.edits += 1
        if self.told is not None and self.told.get(context) != parent:
            self.told[context] = parent
            self.edits += 1

    def correct(self, renames: list[tuple[str, str]]) -> None:
        """The edges as told with `renames` applied, in order ((old, new) of the renames and
        aliases that hold, corrections.renames): after `kb rename kitchen cookroom` the edge
        "kitchen is_a room" is cookroom's, as if it had always been called so, and an undo gives
        it back to kitchen (the edges told are kept, `told`). Where two names become one, the
        edge of the name kept wins; an edge that would join a name to itself or make a cycle is
        left out."""
        told = self.told if self.told is not None else dict(self.parents)

        def renamed(name: str) -> str:
            for old, new in renames:
                if name == old:
                    name = new
            return name

        parents: dict[str, str] = {}
        kept = sorted(told.items(), key=lambda edge: renamed(edge[0]) != edge[0])  # the names kept first
        for child, parent in kept:
            c, p = renamed(child), renamed(parent)
            if c == p or c in parents:
                continue
            node: str | None = p
            while node is not None and node != c:
                node = parents.get(node)
            if node is None:
                parents[c] = p
        for name in (*parents, *parents.values()):
            self.add_context(name)
        if parents != self.parents:
            self.parents = parents
            self.edits += 1
        self.told = None if parents == told else told

    def check_action(self, action: str) -> str:
        if action not in self.actions:
            near = [a for a in self.actions if isinstance(action, str) and a.lower() == action.lower()]
            if not near and isinstance(action, str):
                import difflib

                near = difflib.get_close_matches(action, list(self.actions), n=1)
            hint = f"did you mean {near[0]}? " if near else ""
            raise KnowledgeBaseError(f"unknown action {action!r}; {hint}known actions: {', '.join(self.actions)}")
        return action

    def take(self, other: "Vocabulary") -> None:
        """Add `other`'s actions, contexts and edges; refused, changing nothing, where the two
        hierarchies disagree."""
        for c, p in other.parents.items():
            if self.parents.get(c, p) != p:
                raise KnowledgeBaseError(f"cannot merge: {c} is_a {self.parents[c]} in one KB and is_a {p} in the other")
        for name, desc in other.actions.items():
            self.add_action(name, desc)
        for c in other.contexts:
            self.add_context(c)
        for c, p in other.parents.items():
            self.set_parent(c, p)
        if other.told is not None:  # the edges it was told, before its renames moved them
            self.told = dict(self.told if self.told is not None else self.parents)
            for c, p in other.told.items():
                self.told.setdefault(c, p)

    def copy(self) -> "Vocabulary":
        out = Vocabulary()
        out.actions, out.contexts, out.parents = dict(self.actions), dict(self.contexts), dict(self.parents)
        out.told = None if self.told is None else dict(self.told)
        out.pending = []  # (a copy is of a vocabulary as read or written: settled)
        return out


__all__ = ["Vocabulary"]
