"""`normbot kb ...`: inspect and edit a norm knowledge base file from the shell."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from agent.commands import context_label




def _answer(args: argparse.Namespace) -> int:
    from knowledge import NormKB
    from knowledge.rows import ANSWERS

    context = context_label("the context", args.context)
    parent = context_label("the --is-a context", args.is_a) if args.is_a else None
    if args.id is not None:
        from knowledge.names import check_name

        check_name("the --id", args.id)
    answer = ANSWERS[args.answer]
    retry = None
    with NormKB.edit(args.kb, rule=args.rule or "paper") as kb:  # refused if `kb validate` would reject the KB
        if args.rule and len(kb) and kb.rule.name != args.rule:
            print(f"normbot: note: {args.kb} keeps its own rule, {kb.rule.name}: --rule {args.rule} is for a new KB "
                  f"(`normbot kb show {args.kb} --rule {args.rule}` shows the norms under it)", file=sys.stderr)
        if parent:
            kb.add_context(context, is_a=parent)
        if args.id is not None and (retry := kb.log.get(args.id)) is not None:
            given = (context, args.action, args.operator, answer, args.source, args.location, args.reliability)
            had = (retry.context, retry.action, retry.operator, retry.answer, retry.source, retry.location,
                   retry.reliability)
            if had != given:
                from normbot.errors import KnowledgeBaseError

                raise KnowledgeBaseError(f"{args.kb}: evidence id {args.id!r} already holds another answer "
                                         f"({retry.operator}({retry.action}) in {retry.context}: "
                                         f"{'unknown' if retry.answer is None else ('yes' if retry.answer else 'no')}"
                                         f", from {retry.source}); nothing was added: give a new --id")
            ev = retry
        else:
            ev = kb.add_answer(context, args.action, args.operator, answer, location=args.location,
                               source=args.source, reliability=args.reliability, evidence_id=args.id)
    if retry is not None:
        print(f"{args.kb}: evidence {ev.id} is already recorded (a retry): nothing was added")
    iv = kb.read.interval(context, args.action, args.operator)  # as saved: the sources re-weighed (adaptive)
    print(f"{args.operator}({args.action}) in {context}: {iv}   [evidence {ev.id} saved to {args.kb}]")
    from agent.reasoner import decide

    d = decide(kb, {context: 1.0})[args.action]  # what the robot would now do there (agent/thresholds.yaml)
    print(f"the robot in {context}: {args.action} {d.status.value.upper()}: {d.reason} ({d.detail})")
    return 0


def _show(args: argparse.Namespace) -> int:
    from knowledge import NormKB
    from knowledge.table import render_json, render_markdown, render_text

    from knowledge.store import check_consistent

    kb = NormKB.load(args.kb)
    check_consistent(kb, args.kb)  # a snapshot edited by hand is refused, as `kb answer` refuses it
    if args.rule:
        from knowledge.operations import with_rule

        kb = with_rule(kb, args.rule)
    from knowledge.prior import Priors, sidecar

    kb.use_priors(Priors.load(sidecar(args.kb)))  # the new contexts' priors, as the robot uses them
    if args.sources:
        from knowledge.sources import render_sources

        print(render_sources(kb.read, "json" if args.json else "markdown" if args.markdown else "text"))
        return 0
    render = render_json if args.json else render_markdown if args.markdown else render_text
    print(render(kb.read, args.operator))
    if not args.json and kb.read.sources():
        from knowledge.sources import render_sources

        print("\n" + render_sources(kb.read, "markdown" if args.markdown else "text"))
    if not args.json:
        said = _corrections_said(kb, Path(args.kb))
        if said:
            print("\n" + said)
    return 0


def _corrections_said(kb: Any, path: Path) -> str:
    """A line saying the table is of a corrected history, where it is (found in review: after a
    forget or a rename the table changed and nothing said why), with the command that lists the
    corrections. The log's bytes are looked through for a correction record first (its id begins
    "cx-"): only a log that holds one is read as records."""
    log = kb.read.log.file
    try:
        data = log.read_bytes() if log is not None else b""
    except OSError:
        return ""
    if not (data.startswith(b"cx-") or b"\ncx-" in data):
        return ""
    made = kb.corrections.made()
    if not made:
        return ""
    holding = [c for c in made if c["holds"] and c["kind"] != "undo"]
    kinds = ", ".join(f"{c['kind']} {c['subject']}" + (f" -> {c['target']}" if c.get("target") else "")
                      for c in holding[-3:])
    more = f" (the last: {kinds})" if holding else ""
    return (f"corrections: {len(made)} made, {len(holding)} holding{more}; the table is of the corrected history. "
            f"`normbot kb corrections --state {path.parent}` lists them, `normbot kb undo ID` takes one back")


def _validate(args: argparse.Namespace) -> int:
    import warnings

    from knowledge import NormKB
    from knowledge.evidence import damaged_name
    from knowledge.store import check_consistent
    from normbot.errors import KnowledgeBaseError, NormbotWarning

    with warnings.catch_warnings():  # the damage is this command's error, not a warning
        warnings.simplefilter("ignore", NormbotWarning)
        kb = NormKB.load(args.kb)
    if kb.log.damaged:
        raise KnowledgeBaseError(f"{args.kb}: its evidence log {kb.log.file} ends in {kb.log.damaged} bytes that are "
                                 "not evidence records (a write cut short by a crash, or the file was edited): they "
                                 f"were not taken; `normbot kb repair {args.kb}` keeps them aside in "
                                 f"{damaged_name(kb.log.file).name} and takes the whole records among them")
    check_consistent(kb, args.kb, full=True)  # every interval recomputed from the evidence log
    stored = sum(1 for c in kb.read.contexts for a in kb.read.actions for op in ("P", "O") if kb.read.has_evidence(c, a, op))
    from agent.commands import plural
    from knowledge.prior import Priors, sidecar

    looks = Priors.load(sidecar(args.kb)).visual  # every first look read (a session reads only those it uses)
    print(f"{args.kb}: valid: {plural(len(kb.read.contexts), 'context')}, {plural(len(kb.read.actions), 'action')}, "
          f"{plural(len(kb), 'evidence record')}, {plural(stored, 'norm')} (P and O; F is read from P), all "
          "consistent with the evidence" + (f"; the first looks of {plural(len(looks), 'new place')}" if looks else ""))
    return 0


def _repair(args: argparse.Namespace) -> int:
    """Rebuild KB from its log. A snapshot that is gone takes its rule with it (the evidence log
    holds answers, not the rule they were combined under), so without --rule the repair is
    refused rather than rebuilt under `paper` by default (found in review: a deleted adaptive
    session KB came back as paper, every interval changed, and only a parenthesis said so)."""
    from knowledge import NormKB
    from knowledge.repair import repair_kb

    print(repair_kb(args.kb, NormKB, rule=args.rule).describe())  # it refuses without --rule where none reads back
    return 0


def _merge(args: argparse.Namespace) -> int:
    """Merge A and B into OUT. An OUT that exists is never overwritten: A and B are merged into
    it (its own records and rule kept), and the line printed says so."""
    from knowledge import NormKB
    from knowledge.store import track

    from knowledge.prior import Priors, sidecar

    a, b = NormKB.load(args.a), NormKB.load(args.b)
    # the new places' first looks beside each KB (KB.priors.yaml) are merged with it
    first_looks = [Priors.load(sidecar(p)) for p in (args.output, args.a, args.b)]
    carried = first_looks[0].union(first_looks[1]).union(first_looks[2])
    if args.output.exists():
        with NormKB.edit(args.output, create=False) as out:  # its lock held from load to save
            before = len(out)
            out.absorb(a)
            out.absorb(b)
            if carried.looks:
                carried.save(sidecar(args.output))
        print(f"{args.output} existed, so A and B were merged into it (nothing of it was lost): its {before} "
              f"evidence records + {len(out) - before} new from {args.a} and {args.b} -> {len(out)} "
              f"(shared ids counted once; it keeps its own rule, {out.rule.name})")
        return 0
    from knowledge.operations import merge

    merged = merge(a, b)
    track(merged, args.output)  # as absent now: one written there meanwhile is merged in, not overwritten
    merged.save(args.output)
    if carried.looks:
        carried.save(sidecar(args.output))
    print(f"merged {len(a)} + {len(b)} evidence records into {len(merged)} (shared ids counted once) -> {args.output}")
    return 0


def _pack(args: argparse.Namespace) -> int:
    from knowledge import NormKB
    from knowledge.packs import read_pack
    from normbot.errors import KnowledgeBaseError

    for i, entry in enumerate(read_pack(args.pack)):  # the places as the robot names them
        if context_label("the context", entry.context) != entry.context:
            raise KnowledgeBaseError(f"{args.pack}: norms[{i}] field 'context': {entry.context!r} is named "
                                     f"{context_label('the context', entry.context)!r} by the robot (as `kb answer` and "
                                     "the sessions write it); write that, or the norm never reaches the place")
    with NormKB.edit(args.kb) as kb:
        added = kb.load_pack(args.pack)
    print(f"{args.pack}: {added} new given norms added to {args.kb}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from knowledge.rules import RULES

    kb = sub.add_parser("kb", help="inspect and edit a norm knowledge base (YAML)",
                        description="A knowledge base (KB) holds the norms the robot learned: for each context "
                        "(a kind of place) and action, a Dempster-Shafer interval [Bel, Pl] of 'ACTION is permitted "
                        "(P) / obligatory (O) there', the paper's D_C^[bel,pl] A. It is two files: the snapshot KB "
                        "(YAML; a session's is STATE_DIR/kb.yaml) and its evidence log KB.<id>.log beside it, every "
                        "answer given, the source of truth. `normbot kb COMMAND --help` explains each command.")
    kb_sub = kb.add_subparsers(dest="kb_command", metavar="COMMAND")  # not ACTION: that is a robot's action here
    kb.set_defaults(func=lambda a: kb.print_help() or 2)

    p = kb_sub.add_parser("answer", help="append one yes/no/unknown answer (creates KB if absent)",
                          description="Record a human's answer to 'is ACTION <operator> in CONTEXT?' and "
                          "update the norm's interval under the KB's rule. The file is locked and saved atomically.")
    p.add_argument("kb", type=Path, metavar="KB", help="knowledge base file (created if absent)")
    p.add_argument("context", metavar="CONTEXT",
                   help="scene category, e.g. library; written as the robot does ('Dining Room' -> dining_room)")
    p.add_argument("action", metavar="ACTION", help="e.g. talkQuietly (one of the KB's actions)")
    p.add_argument("answer", choices=["yes", "no", "unknown"], metavar="yes|no|unknown",
                   help="the answer; unknown is logged but adds no evidence")
    p.add_argument("--operator", choices=["P", "O", "F"], default="P",
                   help="P permissible (default), O obligatory, F forbidden")
    p.add_argument("--location", help="location id, e.g. library-1")
    p.add_argument("--source", default="human", help="who answered (default: human)")
    p.add_argument("--reliability", type=float, help="this answer's own reliability in [0, 1] (not estimated; default: the rule weighs it by its source)")
    p.add_argument("--is-a", dest="is_a", metavar="PARENT", help="declare CONTEXT a kind of PARENT")
    p.add_argument("--id", metavar="ID",
                   help="the evidence record's id (default: a new one, printed): a retry with the same ID and the "
                   "same answer adds nothing, so a command killed before it printed can be run again safely")
    p.add_argument("--rule", default=None, choices=list(RULES),
                   help="rule for a new KB (default: paper); an existing KB keeps its own (a note says so)")
    p.set_defaults(func=_answer)

    p = kb_sub.add_parser("show", help="print the norm table (like the paper's Table 2)",
                          description="Rows are actions, columns contexts in first-seen order; cells are "
                          "[bel,pl] rounded to 2 decimals, marked '*' where a context inherits the norm through "
                          "is_a (as the reasoner uses it), '~' where a new place's norm rests on its prior from the "
                          "places it resembles (no answer of its own yet), '-' where never asked. A snapshot "
                          "edited by hand since its save is refused (`normbot kb repair` rebuilds it).")
    p.add_argument("kb", type=Path, metavar="KB")
    p.add_argument("--operator", choices=["P", "O", "F"], default="P", help="which operator (default P)")
    p.add_argument("--rule", choices=list(RULES), help="recompute the intervals under another rule")
    p.add_argument("--sources", action="store_true",
                   help="print each source's estimated reliability instead of the table (with --json: as JSON)")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--markdown", action="store_true", help="a Markdown table")
    fmt.add_argument("--json", action="store_true",
                     help='{"CONTEXT": {"ACTION": [bel, pl]}} for the asked norms only')
    p.set_defaults(func=_show)

    p = kb_sub.add_parser("validate", help="check a KB file; exit 2 with the problem if invalid",
                          description="Read KB and its evidence log (KB.<id>.log) as a session would, every field "
                          "checked, and recompute every stored norm from the log's records. Exit 0 with a count of "
                          "the contexts, actions, records and norms when all of it agrees; else exit 2 with the "
                          "first problem, where it is and what to do (often `normbot kb repair KB`). Nothing is "
                          "written.")
    p.add_argument("kb", type=Path, metavar="KB")
    p.set_defaults(func=_validate)

    p = kb_sub.add_parser("repair", help="rebuild a damaged or missing snapshot from its evidence log",
                          description="The evidence log (KB.<id>.log) is the source of truth. Where the snapshot KB "
                          "is damaged, missing, or disagrees with the log (`kb validate`), rebuild it from every "
                          "record in the log; what was at KB is kept as KB.damaged, and bytes at the log's end that "
                          "are not records as LOG.damaged. A KB that is sound is left as it is.")
    p.add_argument("kb", type=Path, metavar="KB")
    p.add_argument("--rule", choices=list(RULES),
                   help="the rule to rebuild under (default: the one the damaged snapshot names, else paper); "
                   "needed when the snapshot is missing: the evidence log does not say the rule")
    p.set_defaults(func=_repair)

    p = kb_sub.add_parser("merge", help="combine two KBs' evidence (each evidence id once)")
    p.add_argument("a", type=Path, metavar="A")
    p.add_argument("b", type=Path, metavar="B")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", help="where to write the result; an existing OUT is merged into, never overwritten")
    p.set_defaults(func=_merge)

    p = kb_sub.add_parser("pack", help="load a norm pack (YAML of given norms) into a KB",
                          description="A norm pack gives norms for a site or culture (schema_version: 1, kind: "
                          "normbot-norm-pack, a list of norms); knowledge/packs.py shows the layout. Loading it twice "
                          "adds nothing; a norm's own answers always outweigh the pack (told is told).")
    p.add_argument("kb", type=Path, metavar="KB")
    p.add_argument("pack", type=Path, metavar="PACK")
    p.set_defaults(func=_pack)

    from agent.commands.correct import register_kb  # rename, alias, undo, corrections (issue 32)

    register_kb(kb_sub)

