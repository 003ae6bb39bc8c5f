"""Deontic operators and the rules that tie them together.

Three operators over an action A in a context C:

* P(A), permissible: A may be done here.
* F(A), forbidden: F(A) = not P(A). F is not stored on its own: its interval is always the negation
  of P's, so they can never disagree. A "yes" to "is A forbidden?" is a "no" to "is A allowed?".
* O(A), obligatory: A must be done here. O(A) implies P(A), so not P(A) implies not O(A).

Evidence is therefore kept on two primary norms per (context, action), P and O, and every answer
is counted for each primary norm it bears on (`implications`):

    asked  answer   evidence for P   evidence for O
    P      yes      yes              -
    P      no       no               no   (what is not allowed cannot be required)
    F      yes      no               no
    F      no       yes              -
    O      yes      yes              yes  (what is required is allowed)
    O      no       -                no

At query time `close` makes the two intervals agree with O -> P: Bel(P) >= Bel(O) and
Pl(O) <= Pl(P). Worked example: O(walk) answered yes once, P(walk) never asked:
O = [1,1] and P = [1,1] (the O answer was counted for P), so F = [0,0].
Another: P(talkLoudly) no, then O(talkLoudly) yes under the paper rule: P = [0,0] then, by
Yager with weight 0.5, [0,0.5]; O = [0,0] (from the P no) then [0,0.5]; F = [0.5,1].
"""

from __future__ import annotations

from normbot.errors import KnowledgeBaseError

from .ds import Interval

OPERATORS: tuple[str, ...] = ("P", "O", "F")
PRIMARY: tuple[str, ...] = ("P", "O")
OPERATOR_NAMES = {"P": "permissible", "O": "obligatory", "F": "forbidden"}

_IMPLIES: dict[tuple[str, bool], tuple[tuple[str, bool], ...]] = {
    ("P", True): (("P", True),),
    ("P", False): (("P", False), ("O", False)),
    ("F", True): (("P", False), ("O", False)),
    ("F", False): (("P", True),),
    ("O", True): (("O", True), ("P", True)),
    ("O", False): (("O", False),),
}


def check_operator(op: str) -> str:
    if op not in OPERATORS:
        raise KnowledgeBaseError(
            f"unknown deontic operator {op!r}; use P (permissible), O (obligatory) or F (forbidden)"
        )
    return op


def primary_of(op: str) -> str:
    """The stored norm an operator is read from: F is read from P."""
    return "P" if op == "F" else op


def implications(op: str, answer: bool) -> tuple[tuple[str, bool], ...]:
    """(primary operator, polarity) pairs that an answer about `op` is evidence for."""
    return _IMPLIES[(check_operator(op), bool(answer))]


def given_implications(op: str, given: Interval) -> tuple[tuple[str, Interval], ...]:
    """The same for a given interval (a norm pack): masses move along the implications.

    m(O) supports P; m(not P) supports not O; F is read as not P.
    """
    check_operator(op)
    if op == "F":
        given = given.negation()
        op = "P"
    if op == "P":
        out = [("P", given)]
        if given.pl < 1.0:
            out.append(("O", Interval(0.0, given.pl)))
        return tuple(out)
    out = [("O", given)]
    if given.bel > 0.0:
        out.append(("P", Interval(given.bel, 1.0)))
    return tuple(out)


def close(p: Interval, o: Interval) -> tuple[Interval, Interval]:
    """Make P and O agree with O -> P: raise Bel(P) to Bel(O); cap Pl(O) at Pl(P)."""
    if p[0] >= o[0] and o[1] <= p[1]:  # the usual case; indexing, not .bel/.pl, on this hot path
        return p, o
    p_bel = max(p[0], o[0])
    p2 = Interval(p_bel, max(p[1], p_bel))
    o_pl = min(o[1], p2[1])
    return p2, Interval(min(o[0], o_pl), o_pl)


def read(op: str, p: Interval, o: Interval) -> Interval:
    """The interval of operator `op` given the (closed) primary intervals."""
    if op == "P":
        return p
    if op == "O":
        return o
    return p.negation()
