"""`normbot forget PLACE`, `normbot kb rename|alias|undo|corrections`: take back a wrong name (issue 32).

Each correction is made in the norms (knowledge/corrections.py: one more record of the evidence
log) and in the scene model (perception/corrections.py: one more record of its place ledger),
with the same id, so `normbot kb undo ID` takes back both; both are then exactly as if the
corrected history had been the one lived. The state folder's lock is held throughout: refused
while a session runs there.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Callable

from normbot.errors import NormbotError


def _folder(args: argparse.Namespace, *, lock: bool = True) -> Any:
    from agent.state import StateDir

    path = Path(args.state)
    if not path.is_dir():
        raise NormbotError(f"{path}: no such state folder; give the --state folder of the sessions to correct")
    return StateDir(path, lock=lock)


def _apply(args: argparse.Namespace, kb_step: Callable[[Any], Any], model_step: Callable[[Any, str], Any],
           what: str, check: Callable[[Any], None] | None = None, names: bool = False,
           intent: tuple[str, str, str | None] | None = None) -> int:
    """Run one correction on the folder's KB and model (either may be absent or not concerned);
    `check(state)` first, the folder locked, may refuse it. `names`: it may move a context's
    answers to another name (a rename, an alias, an undo), and the new places' priors with them.

    `intent`: the correction as the KB lists it (kind, subject, target). The KB is saved before
    the model: a command killed between the two left the correction made in the norms only. Run
    again, the norms refuse it (made already), and the model's step is made under that
    correction's id (`_made_last`), so one `kb undo ID` takes back both (found in review,
    round 46: it was made under a new id, and the two were listed, and undone, apart)."""
    from knowledge import KnowledgeBaseError, NormKB
    from knowledge.corrections import correction
    from normbot.errors import PerceptionError
    from perception.cbclpr import CBCLPR

    with _folder(args) as state:
        if check is not None:
            check(state)
        done: dict[str, Any] = {"correction": None, "kb": None, "model": None}
        refusals = []
        half = None  # a correction made in the norms only, by a command killed before the model's save
        if state.kb.exists():
            priors = _read_priors(state.kb) if names else None  # before anything changes: may refuse
            kb = NormKB.load(state.kb)
            kb.write_ahead(state.kb)
            held, answered = _names_held(kb), {c for c, _, _ in kb.view.norms}
            try:
                ev = kb_step(kb)
                kb.save(state.kb)
                done["correction"], done["kb"] = ev.id, str(state.kb)
            except KnowledgeBaseError as exc:
                refusals.append(f"the norms: {exc}")
                half = _made_last(kb, intent) if intent is not None else None
                if priors is not None and _catch_up_priors(priors, state.kb, kb):
                    refusals[-1] += " (a new place's first look moved to where that correction puts it)"
            else:
                if priors is not None:
                    _carry_priors(priors, state.kb, held, _names_held(kb), answered)
        if state.model.exists():
            model = CBCLPR.load(state.model)
            if half is not None and half in {c.get("ref") for c in model.corrections()}:
                half = None  # made in the model too: nothing half done
            ref = done["correction"] or half or correction("forget", "-", "-").id  # an id of its own
            try:
                model_step(model, ref)
                model.save(str(state.model))
                done["correction"], done["model"] = ref, str(state.model)
                if half is not None:  # the norms had it already: made in both now, under one id
                    refusals.pop()
                    done["kb"] = str(state.kb)
            except PerceptionError as exc:
                refusals.append(f"the scene model: {exc}")
        if done["correction"] is None:
            raise NormbotError(f"nothing to {what}: " + "; ".join(refusals or [f"{state.path} holds no KB nor model"]))
    if args.json:
        print(json.dumps({**done, "refused": refusals}))
    else:
        parts = [p for p in ("kb", "model") if done[p]]
        print(f"{what}: done in the {' and the '.join('norms' if p == 'kb' else 'scene model' for p in parts)} "
              f"(correction {done['correction']}; `normbot kb undo {done['correction']} --state {args.state}` "
              "takes it back)")
        for r in refusals:
            print(f"  not in {r}")
    return 0


def _made_last(kb: Any, intent: tuple[str, str, str | None]) -> str | None:
    """The id of the KB's last correction `intent` (kind, subject, target) that holds, None if
    none: where the scene model has none of that id, its command was killed before the model's
    save, and the model's step is made under it (`_apply`)."""
    made = [c for c in kb.corrections.made() if (c["kind"], c["subject"], c.get("target")) == intent and c["holds"]]
    return made[-1]["id"] if made else None


def _catch_up_priors(priors: Any, kb_path: Path, kb: Any) -> bool:
    """The first looks put where the KB's renames and aliases, as they hold now, put their
    places' answers, for a command killed after its correction was logged and before the priors
    file's save: the correction is made (its record is on the log the moment it is taken) and a
    re-run is refused as made, so `_carry_priors` never ran (found in review, round 46: the look
    stayed under the old name for good). In the order made, as `_carry_priors` would have moved
    them; `answered`, the contexts with answers under their own names (the records keep the
    name they were given under). True when a look moved (saved then)."""
    from knowledge.corrections import is_correction
    from knowledge.prior import sidecar

    answered = {ev.context for ev in kb.read.evidence if not is_correction(ev)}
    contexts = set(kb.read.contexts)
    moved = False
    for old, new, holds in _names_held(kb).values():
        if holds:
            moved |= priors.carry(old, new, answered)
        elif new not in contexts:  # undone, and nothing else keeps the name: the look goes back
            moved |= priors.carry(new, old)
    if moved:
        priors.save(sidecar(kb_path))
    return moved


def _names_held(kb: Any) -> dict[str, tuple[str, str, bool]]:
    """{correction id: (old, new, whether it holds)} of the KB's renames and aliases."""
    return {c["id"]: (c["subject"], c["target"], c["holds"]) for c in kb.corrections.made()
            if c["kind"] in ("rename", "alias")}


def _read_priors(kb_path: Path) -> Any:
    """The new places' first looks beside the KB (knowledge/prior.py), None without that file;
    one that cannot be read refuses the correction before anything is changed (after, the
    correction would be made and the look left under the old name, with an error)."""
    from knowledge import KnowledgeBaseError
    from knowledge.prior import Priors, sidecar

    if not sidecar(kb_path).exists():
        return None
    try:
        return Priors.load(sidecar(kb_path))
    except KnowledgeBaseError as exc:
        raise NormbotError(f"{exc}; a rename, an alias or an undo moves the new places' priors kept there "
                           "with their names: repair the file, or remove it (its new places then start "
                           "without a prior)") from exc


def _carry_priors(priors: Any, kb_path: Path, before: dict[str, tuple[str, str, bool]],
                  after: dict[str, tuple[str, str, bool]], answered: set[str]) -> None:
    """Move a new place's first look in the priors file beside the KB (knowledge/prior.py) as the
    correction moved its answers: OLD's to NEW for a rename or alias that holds now, back to OLD
    for one that no longer holds (an undo, or an undo of the undo that brought it back).
    `Priors.carry` says when it stays (NEW's own evidence wins; `answered`: the contexts with
    answers before the correction). Moved back whatever OLD was told since: the look is the
    first sight of the place whose answers go back to OLD, and a look that stayed under OLD
    (NEW's won) is found there, nothing to move. Found in review: after `kb rename nursery
    kids_room` the look stayed under "nursery", and kids_room's open norms were [0, 1] again.

    Saved atomically (fsynced, `Priors.save`) after the correction is logged: a command killed
    between the two leaves the look under the name it had, until the same command run again
    catches it up (`_catch_up_priors`); the KB itself is whole either way."""
    from knowledge.prior import sidecar

    flipped = [(cid, old, new, holds) for cid, (old, new, holds) in after.items()
               if before.get(cid, (old, new, False))[2] != holds]
    moved = False
    # taken back latest first, made again in the order they were made (one correction flips at most one)
    for _, old, new, holds in [f for f in reversed(flipped) if not f[3]] + [f for f in flipped if f[3]]:
        moved |= priors.carry(old, new, answered) if holds else priors.carry(new, old)
    if moved:
        priors.save(sidecar(kb_path))


def forget(args: argparse.Namespace) -> int:
    """`normbot forget PLACE`: withdraw the place's answers and its scene increment. Refused for
    the place a stopped session is still in (its name confirmed, its questions not all asked):
    the resumed session would go on asking there, under the budget of the answers withdrawn
    (found in review)."""
    def not_under_way(state: Any) -> None:
        if (state.read_progress().in_progress or {}).get("id") == args.place:
            raise NormbotError(f"{args.place} is the place the session in {args.state} stopped in, still under way: "
                               "run the session again to finish it, then forget it")

    return _apply(args, lambda kb: kb.corrections.forget_place(args.place),
                  lambda m, ref: m.forget(args.place, ref=ref), f"forget {args.place}", check=not_under_way,
                  intent=("forget", args.place, None))


def _label(kind: str, text: str) -> str:
    """A context as the robot's dialogue writes it, as `kb answer` takes it."""
    from agent.commands import context_label

    return context_label(kind, text)


def rename(args: argparse.Namespace) -> int:
    old, new = _label("the old name", args.old), _label("the new name", args.new)
    return _apply(args, lambda kb: kb.corrections.rename_context(old, new), lambda m, ref: m.rename(old, new, ref=ref),
                  f"rename {old} to {new}", names=True, intent=("rename", old, new))


def alias(args: argparse.Namespace) -> int:
    a, b = _label("the name", args.name), _label("the context", args.of)
    return _apply(args, lambda kb: kb.corrections.alias_context(a, b), lambda m, ref: m.rename(a, b, alias=True, ref=ref),
                  f"alias {a} as {b}", names=True, intent=("alias", a, b))


def undo(args: argparse.Namespace) -> int:
    def model_undo(m: Any, ref: str) -> None:
        found = [c for c in m.corrections() if c.get("ref") == args.id]
        if not found:
            from normbot.errors import PerceptionError

            raise PerceptionError(f"no correction {args.id!r} in the scene model")
        m.undo(found[-1]["n"], ref=ref)

    return _apply(args, lambda kb: kb.corrections.undo(args.id), model_undo, f"undo {args.id}", names=True,
                  intent=("undo", args.id, None))


def corrections(args: argparse.Namespace) -> int:
    """`normbot kb corrections`: every correction made in the folder, and whether it holds."""
    from knowledge import NormKB
    from perception.cbclpr import CBCLPR

    with _folder(args, lock=False) as state:  # it only reads: also while a session runs there
        kb = NormKB.load(state.kb).corrections.made() if state.kb.exists() else []
        model = CBCLPR.load(state.model).corrections() if state.model.exists() else []
    rows: dict[str, dict[str, Any]] = {c["id"]: {**c, "in": ["norms"]} for c in kb}
    for c in model:
        ref = c.get("ref") or f"model-{c['n']}"
        row = rows.setdefault(ref, {"id": ref, "kind": c["kind"], "subject": c.get("place", c.get("old", c.get("of"))),
                                    "target": c.get("new"), "holds": c["holds"], "in": []})
        row["in"].append("scene model")
    if args.json:
        print(json.dumps(list(rows.values())))
    else:
        for r in rows.values():
            target = f" -> {r['target']}" if r.get("target") else ""
            print(f"{r['id']}  {r['kind']:<7} {r['subject']}{target}  {'holds' if r['holds'] else 'undone'}  "
                  f"({', '.join(r['in'])})")
        if not rows:
            print("no corrections")
    return 0


def _state(p: argparse.ArgumentParser, lists: bool = False) -> None:
    p.add_argument("--state", type=Path, required=True, metavar="DIR",
                   help="the session folder (its kb.yaml and model.npz)" if lists else
                   "the session folder (its kb.yaml and model.npz are corrected together)")
    p.add_argument("--json", action="store_true", help="print the outcome as JSON")


def register_kb(kb_sub: argparse._SubParsersAction) -> None:
    """`normbot kb rename | alias | undo | corrections`."""
    p = kb_sub.add_parser("rename", help="a context's new name, in the norms and the scene model",
                          description="Every answer and every place told OLD so far counts as NEW (merged with "
                          "NEW when it exists), exactly as if it had always been called so. Nothing is deleted: "
                          "`normbot kb undo ID` takes it back.")
    p.add_argument("old", metavar="OLD")
    p.add_argument("new", metavar="NEW")
    _state(p)
    p.set_defaults(func=rename)
    p = kb_sub.add_parser("alias", help="two names of one kind of room: A joins B (norms and scene model)",
                          description="A is another name of B: their answers and their scene classes (with their "
                          "statistics) are joined, as if always one; places told A later are learned as B.")
    p.add_argument("name", metavar="A")
    p.add_argument("of", metavar="B")
    _state(p)
    p.set_defaults(func=alias)
    p = kb_sub.add_parser("undo", help="take back a correction (forget, rename, alias, or an undo)")
    p.add_argument("id", metavar="ID", help="the correction's id (`normbot kb corrections` lists them)")
    _state(p)
    p.set_defaults(func=undo)
    p = kb_sub.add_parser("corrections", help="list the corrections made in a session folder")
    _state(p, lists=True)
    p.set_defaults(func=corrections)


def register(sub: argparse._SubParsersAction) -> None:
    """`normbot forget PLACE`."""
    p = sub.add_parser("forget", help="withdraw one place: its answers and what the scene model learned there",
                       description="The place's answers are marked withdrawn in the evidence log (a record "
                       "appended, nothing deleted) and its increment is taken out of the scene model exactly "
                       "(from the stored counts and sums): both as if the place had never been visited. "
                       "`normbot kb undo ID` takes it back.")
    p.add_argument("place", metavar="PLACE", help="the place's id, e.g. 03-kitchen")
    _state(p)
    p.set_defaults(func=forget)
