"""Scene labels: one canonical form, and near-duplicate detection before a new category is made.

Canonical form: lower-case snake_case (letters, digits and "_"), the last word singular:
"Dining Room", "dining-room", "Dining_Rooms " -> "dining_room". A leading "a", "an", "the",
"this is", "it is", "it's" is dropped ("It's a kitchen" -> "kitchen"). Plurals are undone on the
last word only, by simple English rules with a short list of exceptions (see `singular`).

A typed label that is not known but lies close to a known one ("bath room", "bathrom") is
confirmed with the human ("Did you mean bathroom?") rather than silently made a new category.
Close means a typo of the same name, not another name a letter or two away: "dining room" is
not taken for "living room" (`typo_cost`).
"""

from __future__ import annotations

import unicodedata
from collections import Counter
from functools import lru_cache
from typing import Iterable

from normbot.errors import DialogueError
#: Leading words dropped from a typed label ("it's a kitchen" -> "kitchen"), as word tuples.
_LEADING_FILLERS = (("this", "is"), ("that", "is"), ("it", "is"), ("its",), ("a",), ("an",), ("the",))

#: Words ending in "s" that are not plurals (or whose singular is themselves).
_NOT_PLURAL = frozenset(
    {
        "bus", "campus", "canvas", "chaos", "class", "glass", "gas", "lens", "news", "series",
        "species", "status", "corpus", "atlas", "chorus", "physics", "gymnastics", "always",
        "this", "its", "is", "was", "has", "yes", "us", "plus", "christmas", "analysis",
        "terrace", "oasis", "thesis", "basis", "crisis", "tennis", "billiards", "barracks",
    }
)
_IRREGULAR = {"men": "man", "women": "woman", "children": "child", "people": "person"}


#: Singulars in -fe whose plural is -ves, and in -ie whose plural is -ies.
_FE_WORDS = frozenset({"knife", "wife", "life"})
_IE_WORDS = frozenset({"movie", "cookie", "pie", "tie", "lie", "selfie", "brownie", "prairie", "zombie"})


def singular(word: str) -> str:
    """The singular of one lower-case English word, by simple rules.

    "bathrooms" -> "bathroom", "libraries" -> "library", "benches" -> "bench",
    "boxes" -> "box", "class" -> "class", "bus" -> "bus".
    """
    if word in _IRREGULAR:
        return _IRREGULAR[word]
    if len(word) <= 3 or word in _NOT_PLURAL or not word.endswith("s"):
        return word
    if word.endswith(("ss", "us", "is")):
        return word
    if word.endswith("es") and word[:-2] in _NOT_PLURAL:  # buses, gases, canvases, lenses
        return word[:-2]
    if word.endswith("ves") and word[:-3] + "fe" in _FE_WORDS:  # knives, wives
        return word[:-3] + "fe"
    if word.endswith("ies") and len(word) > 4 and word[:-1] not in _IE_WORDS:  # libraries, not movies
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "sses", "xes", "zes")):
        return word[:-2]
    return word[:-1]


def words(text: str) -> list[str]:
    """The words of `text`, case-folded (NFKC): runs of letters, digits and combining marks in
    any script ("Küche", "Nähzimmer", "रसोई"); an apostrophe is dropped ("it's" -> "its"),
    everything else separates words."""
    text = unicodedata.normalize("NFKC", text).casefold().replace("'", "").replace("\u2019", "")
    if not text.isascii():
        text = "".join(c if c.isalnum() or unicodedata.category(c)[0] == "M" else " " for c in text)
    else:
        text = "".join(c if c.isalnum() else " " for c in text)
    return text.split()


def normalise_label(text: str) -> str:
    """The canonical form of a scene label typed or spoken by a human; see the module docstring.

    Raises DialogueError when nothing usable is left ("", "the", "!!!").
    """
    if not isinstance(text, str):
        raise DialogueError(f"a scene label must be text, got {type(text).__name__}")
    parts = words(text)
    stripped = True
    while stripped and parts:
        stripped = False
        for filler in _LEADING_FILLERS:
            if len(parts) > len(filler) and tuple(parts[: len(filler)]) == filler:
                parts = parts[len(filler) :]
                stripped = True
                break
    if not parts:
        raise DialogueError(f"scene label {text!r} has no letters or digits; type a name like 'kitchen'")
    # "the", "it is": no name (found in review); a lone letter is one (rooms "A", "B" of a building)
    if any(tuple(parts) == filler for filler in _LEADING_FILLERS) and parts != ["a"]:
        raise DialogueError(f"scene label {text!r} is no name; type a name like 'kitchen'")
    parts[-1] = singular(parts[-1])
    return "_".join(parts)


def compact(label: str) -> str:
    """A label with its separators removed, for near-duplicate checks: "bath_room" -> "bathroom"."""
    return label.replace("_", "")


def edit_distance(a: str, b: str) -> int:
    """Optimal-string-alignment distance: insertions, deletions, substitutions, adjacent swaps."""
    if a == b:
        return 0
    prev2: list[int] = []
    prev = list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        cur = [i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            cost = 0 if ca == cb else 1
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + cost)
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                cur[j] = min(cur[j], prev2[j - 2] + 1)
        prev2, prev = prev, cur
    return prev[len(b)]


#: What a slip of the finger costs in `typo_cost`: a letter left out, doubled or swapped with the
#: next is cheaper than a wrong letter, which is how different words differ ("dining" / "living").
SLIP_COST, WRONG_LETTER_COST = 2, 3


def typo_cost(a: str, b: str) -> int:
    """Optimal-string-alignment distance weighted for typing: an insertion, a deletion or an
    adjacent swap costs SLIP_COST, a substitution WRONG_LETTER_COST."""
    if a == b:
        return 0
    slip, wrong = SLIP_COST, WRONG_LETTER_COST
    prev2: list[int] = []
    prev = [slip * j for j in range(len(b) + 1)]
    for i, ca in enumerate(a, 1):
        cur = [slip * i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            cur[j] = min(prev[j] + slip, cur[j - 1] + slip, prev[j - 1] + (0 if ca == cb else wrong))
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                cur[j] = min(cur[j], prev2[j - 2] + slip)
        prev2, prev = prev, cur
    return prev[len(b)]


def typo_cost_within(a: str, b: str, limit: int) -> int | None:
    """`typo_cost(a, b)` when it is at most `limit`, else None; the same table, but only the
    band of cells a path of cost <= `limit` can cross (each step off the diagonal is a slip), and
    it stops once two rows in a row are all over `limit` (every path crosses one of them: a
    swap skips a row, never two). What `find_near_duplicate` asks, many times faster."""
    if a == b:
        return 0
    slip, wrong = SLIP_COST, WRONG_LETTER_COST
    band = limit // slip
    if abs(len(a) - len(b)) > band:
        return None
    over = limit + 1
    prev2: list[int] = []
    prev = [slip * j if j <= band else over for j in range(len(b) + 1)]
    for i, ca in enumerate(a, 1):
        cur = [slip * i if i <= band else over] + [over] * len(b)
        for j in range(max(1, i - band), min(len(b), i + band) + 1):
            cb = b[j - 1]
            v = min(prev[j] + slip, cur[j - 1] + slip, prev[j - 1] + (0 if ca == cb else wrong))
            if i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                v = min(v, prev2[j - 2] + slip)
            cur[j] = min(v, over)
        if min(cur) > limit and min(prev) > limit:
            return None
        prev2, prev = prev, cur
    return prev[len(b)] if prev[len(b)] <= limit else None


def _letters_apart(a: "Counter[str]", b: "Counter[str]") -> int:
    """A lower bound on the edits between two words, from their letter counts alone (the bag
    distance): a swap keeps the letters, and an insertion, a deletion or a substitution changes
    the count of at most one letter on each side, so it takes at least this many of them, each
    costing SLIP_COST or more in `typo_cost`. Counting is much cheaper than `typo_cost`'s table."""
    more = fewer = 0  # letters `a` has more of than `b`, and fewer
    for letter, n in a.items():
        d = n - b.get(letter, 0)
        if d > 0:
            more += d
        else:
            fewer -= d
    for letter, n in b.items():
        if letter not in a:
            fewer += n
    return max(more, fewer)


@lru_cache(maxsize=4096)
def _shape(label: str) -> tuple[str, "Counter[str]", int]:
    """A known label's compact form, its letter counts and its `near_threshold`: computed once
    per label, as `find_near_duplicate` meets the same known labels again and again."""
    short = compact(label)
    return short, Counter(short), near_threshold(label)


def near_threshold(label: str) -> int:
    """The largest `typo_cost` at which a typed name still counts as a typo of the known `label`:
    one slip or one wrong letter up to 7 letters (compact length); from 8, two edits of which at
    most one is a wrong letter ("staircas", filed as "stairca", is still "staircase"). Two wrong
    letters make another word ("ballroom" / "bathroom"), not a typo."""
    if len(compact(label)) < 8:
        return WRONG_LETTER_COST
    return SLIP_COST + WRONG_LETTER_COST


def find_near_duplicate(label: str, known: Iterable[str]) -> str | None:
    """The known label that `label` (canonical) probably means, or None.

    None when `label` is itself known or nothing is close. "Close": the same letters once the
    separators are removed ("bath_room" ~ "bathroom"), or a typo of it: within `near_threshold`
    of the compact forms by `typo_cost` ("bathrom", "kitchne"), which tells a typo from another
    name (no two of Places365's indoor categories are close: tests/test_dialogue_labels.py).
    Among several, the lowest cost wins, then the first in `known`'s order.
    """
    known = list(known)
    if label in known:
        return None
    target = compact(label)
    letters = Counter(target)
    best: tuple[int, int, str] | None = None
    for index, other in enumerate(known):
        other_compact, other_letters, limit = _shape(other)  # limit: how many typos the name meant allows
        if other_compact == target:
            cost = 0
        else:
            if abs(len(other_compact) - len(target)) * SLIP_COST > limit:
                continue
            if _letters_apart(letters, other_letters) * SLIP_COST > limit:  # a cheap lower bound
                continue
            within = typo_cost_within(target, other_compact, limit)
            if within is None:
                continue
            cost = within
        if best is None or (cost, index) < best[:2]:
            best = (cost, index, other)
    return None if best is None else best[2]


def doubt_text(label: str, looks_like: str | None, *, guess: bool = False) -> str:
    """The question asked once when a name contradicts what the robot sees, in plain words:
    "This looks like the bathroom I know. Is it really the kitchen?" (`looks_like` a known
    category the place resembles), or "This does not look like the kitchen I know. Is it really
    the kitchen?" (it resembles none). After a "yes" to the robot's own guess that was a near
    thing (`guess`), the robot says it was not sure of it: "I was not sure: this looks only a
    little like the kitchen I know. Is it really the kitchen?"."""
    named = label.replace("_", " ")
    if looks_like is not None and looks_like != label:
        return f"This looks like the {looks_like.replace('_', ' ')} I know. Is it really the {named}?"
    if guess:
        return f"I was not sure: this looks only a little like the {named} I know. Is it really the {named}?"
    return f"This does not look like the {named} I know. Is it really the {named}?"
