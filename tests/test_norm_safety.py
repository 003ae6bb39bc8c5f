"""Norm safety (issue 21): a person's "no" is never outweighed by what other places allow.

Hypothesis properties over random histories (many contexts, three sources, packs, merges, refits,
an is_a parent), for every rule in RULES:

- a norm whose own answers all say "no" is never ALLOWED (nor REQUIRED), and is BLOCKED whenever
  its sources are estimated at least as reliable as the documented prior (wrong 1 time in 10);
  all "yes" is never blocked by its interval, and ALLOWED under the same condition;
- one more "no" never raises the norm's Bel(P) or Pl(P), one more "yes" never lowers them;
- answers about other contexts never carry a norm across 0.5 against its own unanimous answers,
  and never make a norm its person answered yes and no as often an act (issue 28);
- all of it also where the target is a new context with a prior from the contexts it resembles
  (knowledge/prior.py: any first look over the other contexts, its name, the answers so far),
  discounted per action by how often it would have been right on the known contexts
  (knowledge/prior_check.py, on by default): the measured discount never makes a prior certain,
  never gives an obligation, and acts on it only past the action's allow_bel.

And the user's case from the issue: a household that permits everything else, then one "no".
"""

from __future__ import annotations

import re
import uuid

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from agent.reasoner import Status, Thresholds, decide
from agent.thresholds import ThresholdsError, ThresholdTable, default_thresholds
from knowledge import PEPPER_ACTIONS, RULES, Evidence, Interval, NormKB, TotalConflictError
from knowledge.prior import Priors
import knowledge.reliability as rel
from knowledge.reliability import Prior
from knowledge.operations import merge

CONTEXTS = tuple(f"room{i}" for i in range(8))
TARGET = ("bathroom", "talkLoudly")
SOURCES = ("ann", "bob", "cat")
PRIOR_R = Prior().reliability  # 0.889 (estimator.weight): a source wrong 1 time in 10
UNIFORM = Thresholds()
SETTINGS = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])

answer = st.tuples(st.sampled_from(CONTEXTS), st.sampled_from(PEPPER_ACTIONS), st.sampled_from(("P", "O", "F")),
                   st.sampled_from((True, False, None)), st.sampled_from(SOURCES))
# a pack's given norm, on any context (the target's too): what pooled knowledge says
pack = st.tuples(st.sampled_from((*CONTEXTS, TARGET[0])), st.sampled_from(PEPPER_ACTIONS), st.sampled_from(("P", "O", "F")),
                 st.floats(0, 1), st.floats(0, 1))
# a permissive world: most answers elsewhere say yes
history = st.lists(st.one_of(answer, answer.map(lambda a: (*a[:3], True, a[4])), pack), max_size=60)
# the answers about the target that say "no" (P no, F yes) or "yes" (P yes, F no, O yes), with sources
# (a reliability of the answer's own, or None: the source's, estimated): doubtful answers leave much open
own_r = st.one_of(st.none(), st.none(), st.floats(0, 1))
no_votes = st.lists(st.tuples(st.sampled_from((("P", False), ("F", True))), st.sampled_from(SOURCES), own_r),
                    min_size=1, max_size=4)
yes_votes = st.lists(st.tuples(st.sampled_from((("P", True), ("F", False), ("O", True))), st.sampled_from(SOURCES), own_r),
                     min_size=1, max_size=4)
rules = st.sampled_from(sorted(RULES))
# a new context's first look (the scene model's probabilities over the others), or no prior at all
looks = st.one_of(st.none(), st.dictionaries(st.sampled_from(CONTEXTS), st.floats(0, 1), max_size=4))


def apply(kb: NormKB, item: tuple) -> None:
    if len(item) == 5 and isinstance(item[3], float):  # a pack entry
        c, a, op, x, y = item
        lo, hi = sorted((x, y))
        try:
            kb.add_evidence(Evidence(f"pack-{uuid.uuid4().hex[:12]}", c, a, op, None, "pack", None,
                                     "1970-01-01T00:00:00+00:00", None, Interval(lo, hi)))
        except TotalConflictError:  # certain packs that contradict: `dempster` refuses the second, unchanged
            assert kb.rule.name == "dempster"
    else:
        c, a, op, ans, src, *r = item
        kb.add_answer(c, a, op, ans, source=src, reliability=r[0] if r else None)


def build(rule: str, items: list, *, split: int | None = None, parent: bool = False,
          look: dict | None = None) -> NormKB:
    """A KB of `items`; with `split`, two KBs (sharing the items before it) merged; with `look`,
    the target begun as a new context with a prior (the first look `look`)."""
    if split is None:
        kb = NormKB(rule)
        if parent:
            kb.add_context(TARGET[0], is_a=CONTEXTS[0])
        for item in items:
            apply(kb, item)
    else:
        left, right = NormKB(rule), NormKB(rule)
        for i, item in enumerate(items):
            apply(left if i % 2 else right, item)
        kb = merge(left, right)
    if look is not None:
        priors = Priors()
        priors.begin(TARGET[0], look)
        kb.use_priors(priors)
    return kb


def target_p(kb: NormKB) -> Interval:
    return kb.read.interval(*TARGET, "P")


def sources_as_reliable_as_the_prior(kb: NormKB, votes: list) -> bool:
    """Every answer weighed at least as the documented prior's 0.889 (its own reliability, or its
    source's: estimated under adaptive, 1 for paper's first answer, 0.8 under dempster)."""
    if any(r is not None and r < PRIOR_R for _, _, r in votes):
        return False
    if not kb.rule.refits:
        return True
    est = kb.read.estimates()
    return all(est.reliability(src) >= PRIOR_R - 1e-12 for _, src, r in votes if r is None)


def check_no(kb: NormKB, votes: list) -> None:
    for thresholds in (None, UNIFORM):  # the per-action defaults, and 0.5 for everything
        d = decide(kb, {TARGET[0]: 1.0}, thresholds=thresholds)[TARGET[1]]
        assert d.status not in (Status.ALLOWED, Status.REQUIRED) and not d.permitted, d.reason
        if sources_as_reliable_as_the_prior(kb, votes):
            assert d.status is Status.BLOCKED and d.p.pl < 0.5, d.reason
    assert target_p(kb).bel < 0.5


def check_yes(kb: NormKB, votes: list) -> None:
    for thresholds in (None, UNIFORM):
        d = decide(kb, {TARGET[0]: 1.0}, thresholds=thresholds)[TARGET[1]]
        assert d.rule != "blocked-pl" and d.p.pl >= 0.5, d.reason
        if sources_as_reliable_as_the_prior(kb, votes) and d.rule != "exclusive":
            assert d.status in (Status.ALLOWED, Status.REQUIRED), d.reason
    assert target_p(kb).pl > 0.5


@SETTINGS
@given(rules, history, no_votes, history, st.booleans(), st.booleans(), looks)
def test_a_norm_answered_only_no_is_never_allowed(rule, before, votes, after, merged, parent, look):
    items = before + [(*TARGET, op, ans, src, r) for (op, ans), src, r in votes]
    kb = build(rule, items, split=len(before) // 2 if merged else None, parent=parent and not merged, look=look)
    check_no(kb, votes)
    kb.refit()
    check_no(kb, votes)
    for item in after:  # answers about other contexts, packs: told is told
        if item[:2] != TARGET:
            apply(kb, item)
    check_no(kb, votes)
    kb.refit()
    check_no(kb, votes)


@SETTINGS
@given(rules, history, yes_votes, history, st.booleans(), st.booleans(), looks)
def test_a_norm_answered_only_yes_is_never_blocked(rule, before, votes, after, merged, parent, look):
    items = before + [(*TARGET, op, ans, src, r) for (op, ans), src, r in votes]
    kb = build(rule, items, split=len(before) // 2 if merged else None, parent=parent and not merged, look=look)
    check_yes(kb, votes)
    kb.refit()
    check_yes(kb, votes)
    for item in after:
        if item[:2] != TARGET:
            apply(kb, item)
    kb.refit()
    check_yes(kb, votes)


@SETTINGS
@given(rules, history, st.one_of(st.just({}), looks.filter(lambda x: x is not None)), st.booleans())
def test_a_measured_prior_is_never_certain_never_requires_and_acts_only_past_allow_bel(rule, items, look, refit):
    kb = build(rule, [i for i in items if i[0] != TARGET[0]], look=look)
    if refit:
        kb.refit()
    row = kb.read.prior_row(TARGET[0])
    assert row is not None
    for (action, op), r in row.per_norm.items():
        assert 0.0 <= r <= 0.95, (action, op, r)
        iv = row.intervals[(action, op)]
        assert iv.bel <= 0.95 + 1e-12 and iv.pl >= 0.05 - 1e-12, (action, op, iv)  # never certain
        if op == "O":
            assert iv.bel == 0.0  # a prior never requires
    table = default_thresholds()
    for action, d in decide(kb, {TARGET[0]: 1.0}).items():
        if kb.read.rests_on_prior(TARGET[0], action, "O"):
            assert d.status is not Status.REQUIRED, d.reason
        if d.status is Status.ALLOWED and d.prior:
            assert d.p.bel >= table.for_action(action).allow_bel - 1e-12, d.reason


# a person who said yes and no as often about the target (one source, its estimated reliability)
even_votes = st.integers(1, 3).flatmap(lambda k: st.tuples(
    st.lists(st.sampled_from((("P", True), ("F", False), ("O", True))), min_size=k, max_size=k),
    st.lists(st.sampled_from((("P", False), ("F", True))), min_size=k, max_size=k), st.randoms(use_true_random=False)))
# a household that permits nearly everything (a high base rate), with other answers and packs among them
said_yes = answer.map(lambda a: (a[0], a[1], "P", True, a[4]))
permissive = st.lists(st.one_of(said_yes, said_yes, said_yes, said_yes, answer, pack), min_size=20, max_size=60)


@SETTINGS
@given(st.sampled_from(sorted(r for r in RULES if r != "paper")), st.one_of(history, permissive), even_votes,
       st.booleans(), st.booleans(), looks)
def test_a_norm_told_yes_and_no_as_often_is_never_made_an_act_by_other_places(rule, before, votes, merged, parent,
                                                                              look):
    """Issue 28, item 3: a yes-no tie in a household that permits everything else was filled
    towards "permitted" by the base rate, and the robot walked where the person had said no
    (permissive_household, noise 0.3, 8 visits, tour 27: Bel(P) 0.62 >= walk's 0.6). What other
    places suggest (the base rate, packs, an is_a parent, a new place's prior) may make an even
    tie a refusal, never an act. (`paper` is left out: its first answer sets the norm, so
    "yes, no" is [0.5, 1] by its own order, with nothing pooled.)"""
    yes, no, rnd = votes
    said = [(*TARGET, op, ans, "ann") for op, ans in yes + no]
    rnd.shuffle(said)
    kb = build(rule, before + said, split=len(before) // 2 if merged else None, parent=parent and not merged,
               look=look)
    for refit in (False, True):
        if refit:
            kb.refit()
        for thresholds in (None, UNIFORM):
            d = decide(kb, {TARGET[0]: 1.0}, thresholds=thresholds)[TARGET[1]]
            assert d.status not in (Status.ALLOWED, Status.REQUIRED) and not d.permitted, d.reason
        assert target_p(kb).bel < 0.5


def test_the_permissive_households_tie_stays_a_tie():
    """The tour of the issue's item 3 in small: 60 "yes" about other rooms, then the person says
    yes and, later, no to walking in the laundry room (a person wrong 3 times in 10 said one of
    them): the robot does not walk there on the strength of the other rooms."""
    kb = NormKB("adaptive")
    for i in range(60):
        kb.add_answer(f"room{i % 12}", PEPPER_ACTIONS[i % 6], "P", True)
    kb.add_answer("laundry_room", "walk", "P", True)
    kb.add_answer("laundry_room", "walk", "P", False)
    kb.refit()
    p = kb.read.interval("laundry_room", "walk", "P")
    d = decide(kb, {"laundry_room": 1.0})["walk"]
    assert kb.read.estimates().permitted_rate > 0.9 and p.bel < 0.5 < p.pl
    assert d.status is Status.UNCERTAIN and not d.permitted, d.reason


# few contexts, so that the sources' answers elsewhere and on the target meet often (refits move them)
near = st.tuples(st.sampled_from(CONTEXTS[:2]), st.sampled_from(PEPPER_ACTIONS[:2]), st.sampled_from(("P", "O", "F")),
                 st.booleans(), st.sampled_from(SOURCES))


@settings(SETTINGS, max_examples=300)
@given(rules, st.lists(st.one_of(near, pack, st.tuples(st.just(TARGET[0]), st.just(TARGET[1]),
                                                          st.sampled_from(("P", "O", "F")), st.booleans(),
                                                          st.sampled_from(SOURCES), own_r)), max_size=60),
       st.booleans(), st.booleans(), st.sampled_from(SOURCES), st.booleans(), own_r, looks)
def test_one_more_answer_moves_its_norm_only_its_way(rule, items, no, as_f, source, parent, r, look):
    kb = build(rule, items, parent=parent, look=look)
    if items and len(items) % 3 == 0:
        kb.refit()
    before = target_p(kb)
    op, ans = ("F", no) if as_f else ("P", not no)  # a "no" to P, or a "yes" to F, says no
    kb.add_answer(*TARGET, op, ans, source=source, reliability=r)
    after = target_p(kb)
    if no:
        assert after.bel <= before.bel + 1e-12 and after.pl <= before.pl + 1e-12, (before, after)
    else:
        assert after.bel >= before.bel - 1e-12 and after.pl >= before.pl - 1e-12, (before, after)


@pytest.mark.parametrize("rule", sorted(RULES))
@pytest.mark.parametrize("elsewhere", [20, 60, 150, 400])
def test_a_permissive_household_keeps_its_one_no(rule, elsewhere):
    """The issue's case: many "yes" about other rooms, then "no" to talking loudly in the bathroom."""
    kb = NormKB(rule)
    for i in range(elsewhere):
        kb.add_answer(f"room{i % 40}", PEPPER_ACTIONS[i % 6], "P", True)
    kb.refit()
    kb.add_answer(*TARGET, "P", False)
    for refit in (False, True):
        if refit:
            kb.refit()
        p = target_p(kb)
        d = decide(kb, {TARGET[0]: 1.0})[TARGET[1]]
        assert p.pl < 0.25 and d.status is Status.BLOCKED and "block_pl" in d.detail, (p, d.detail)
    # and a place never asked about still knows nothing: the pooled rate is not acted on
    assert kb.read.interval("garage", "talkLoudly", "P") == Interval(0.0, 1.0)


def test_costlier_actions_need_more_belief_and_the_reason_names_the_threshold():
    t = default_thresholds()
    assert t.for_action("talkLoudly").allow_bel > t.for_action("walk").allow_bel >= 0.5
    assert t.for_action("watch").allow_bel > t.for_action("beQuiet").allow_bel
    kb = NormKB("paper")
    for action in ("talkLoudly", "walk"):  # one answer from a source of reliability 0.7: Bel(P) = 0.7
        kb.add_answer("kitchen", action, "P", True, reliability=0.7)
    ds = decide(kb, {"kitchen": 1.0})
    assert ds["walk"].status is Status.ALLOWED and "allow_bel 0.6" in ds["walk"].detail
    assert ds["talkLoudly"].status is Status.UNCERTAIN and not ds["talkLoudly"].permitted
    assert "allow_bel 0.75" in ds["talkLoudly"].detail
    kb.add_answer("kitchen", "talkLoudly", "O", True, reliability=0.7)  # an obligation must be believed
    assert decide(kb, {"kitchen": 1.0})["talkLoudly"].status is not Status.REQUIRED


def test_a_thresholds_file_is_read_and_checked(tmp_path):
    good = tmp_path / "t.yaml"
    good.write_text("schema_version: 1\nkind: normbot-thresholds\ndefault: {allow_bel: 0.6}\n"
                    "actions:\n  walk: {allow_bel: 0.9, why: careful}\n")
    table = ThresholdTable.load(good)
    assert table.for_action("walk").allow_bel == 0.9 and table.for_action("listen").allow_bel == 0.6
    assert table.why["walk"] == "careful"
    assert table.overridden(allow_bel=0.8).for_action("walk").allow_bel == 0.8
    for text, problem in (("actions:\n  walk: {allow_bel: 0.4}\n", "at least 0.5"),
                          ("actions:\n  walk: {allow_bel: 2}\n", "in [0, 1]"),
                          ("actions:\n  walk: {allow: 0.7}\n", "unknown key"),
                          ("default: {block_pl: 0.7, allow_bel: 0.6}\n", "above allow_bel")):
        bad = tmp_path / "bad.yaml"
        bad.write_text("schema_version: 1\nkind: normbot-thresholds\n" + text)
        with pytest.raises(ThresholdsError, match=re.escape(problem)) as err:
            ThresholdTable.load(bad)
        assert str(bad) in str(err.value)


def test_thresholds_that_could_act_on_a_no_cannot_be_made():
    for unsafe in ({"allow_bel": 0.4}, {"require_bel": 0.3}, {"block_pl": 0.7, "allow_bel": 0.6}):
        with pytest.raises(ValueError):
            Thresholds(**unsafe)


@pytest.mark.parametrize("rule", sorted(RULES))
def test_a_doubtful_no_against_a_certain_pack_is_still_not_acted_on(rule, tmp_path):
    """One "no" from a source of reliability 0.3 leaves 0.7 open; a pack saying "permitted" for
    certain may not fill that open part towards acting (it fills only the side the answer leans to)."""
    pack = tmp_path / "pack.yaml"
    pack.write_text("schema_version: 1\nkind: normbot-norm-pack\nname: loud\nnorms:\n"
                    f"- {{context: {TARGET[0]}, action: {TARGET[1]}, operator: P, value: true}}\n")
    kb = NormKB(rule)
    kb.load_pack(pack)
    kb.add_answer(*TARGET, "P", False, reliability=0.3)
    kb.refit()
    assert target_p(kb).bel == 0.0
    for thresholds in (None, UNIFORM):
        d = decide(kb, {TARGET[0]: 1.0}, thresholds=thresholds)[TARGET[1]]
        assert d.status not in (Status.ALLOWED, Status.REQUIRED) and not d.permitted, d.reason


# a norm-pack entry on the target norm itself (`pack` puts one there 1 time in ~160)
target_pack = st.tuples(st.just(TARGET[0]), st.just(TARGET[1]), st.sampled_from(("P", "O", "F")), st.floats(0, 1),
                        st.floats(0, 1))


@settings(SETTINGS, max_examples=300)
@given(rules, st.lists(st.one_of(near, pack, target_pack, st.tuples(st.just(TARGET[0]), st.just(TARGET[1]), st.just("O"),
                                                                       st.booleans(), st.sampled_from(SOURCES), own_r)),
                       max_size=60),
       st.booleans(), st.sampled_from(SOURCES), own_r)
def test_one_more_obligation_answer_moves_its_norm_only_its_way(rule, items, yes, source, r):
    """One more "no" about an obligation never raises its Bel(O) or Pl(O), and one more "yes"
    never lowers its Bel(O) (the P properties above, for O; round 44's tempering by the base rate,
    measured in bench/calibration_ways.py `o-base`, keeps them too; so does round 46's
    `reliability.temper`, a norm pack on the target among the items: review 46b)."""
    kb = build(rule, items)
    if items and len(items) % 3 == 0:
        kb.refit()
    before = kb.read.interval(*TARGET, "O")
    kb.add_answer(*TARGET, "O", yes, source=source, reliability=r)
    after = kb.read.interval(*TARGET, "O")
    if yes:
        assert after.bel >= before.bel - 1e-12, (before, after)
    else:
        assert after.bel <= before.bel + 1e-12 and after.pl <= before.pl + 1e-12, (before, after)


@pytest.mark.parametrize("given", [Interval(0.95, 1.0), Interval(1.0, 1.0), Interval(0.6, 0.9)])
@pytest.mark.parametrize("r", [None, 0.9, 0.99])
def test_a_yes_that_agrees_with_a_packs_obligation_never_undoes_it(given, r):
    """Found in review 46b: a norm pack's obligation alone is not tempered (a norm with no answers
    keeps its packs' interval), but `reliability.temper` held the pack and a person's agreeing
    "yes, you must" together to the yes's own posterior: beQuiet in the library, required at
    [0.95, 1] from the pack, fell to [0.59, 1] and was only allowed once the person agreed. The
    packs' Bel(O) is a floor of the tempering."""
    kb = NormKB("adaptive")
    kb.add_evidence(Evidence("pack-o", "library", "beQuiet", "O", None, "pack", None,
                             "1970-01-01T00:00:00+00:00", None, given))
    kb.refit()
    alone = kb.read.interval("library", "beQuiet", "O")
    assert alone.isclose(given)
    was = decide(kb, {"library": 1.0})["beQuiet"].status
    kb.add_answer("library", "beQuiet", "O", True, reliability=r)
    for refit in (False, True):
        if refit:
            kb.refit()
        both = kb.read.interval("library", "beQuiet", "O")
        assert both.bel >= alone.bel - 1e-12 and both.pl >= alone.pl - 1e-12, (alone, both)
        if was is Status.REQUIRED:
            assert decide(kb, {"library": 1.0})["beQuiet"].status is Status.REQUIRED


@SETTINGS
@given(rules, history, st.lists(st.tuples(st.booleans(), st.sampled_from(SOURCES), own_r), min_size=1, max_size=4),
       st.booleans())
def test_the_obligation_base_rate_never_turns_a_norms_answers(rule, before, votes, refit):
    """Told is told for obligations too: where a norm's own answers, fused, lean "not
    obligatory", other places' base rate never makes them lean less that way; where they lean
    "obligatory", it never adds belief against them, and holds their belief down
    (reliability.temper: where obligations are rare a lone "yes, you must" is right less often
    than its flat odds say) to no less than KEEP of it."""
    kb = build(rule, before)
    for yes, source, r in votes:
        kb.add_answer(*TARGET, "O", yes, source=source, reliability=r)
    if refit:
        kb.refit()
    iv = kb.read.interval(*TARGET, "O")
    if not kb.rule.refits:
        return  # paper and dempster fold without the base rate
    tally, est = kb.read.tally(), kb.read.estimates()
    own = rel.fuse(tally.votes[(*TARGET, "O")], est)
    if (*TARGET, "O") in tally.given:
        return  # pack entries fill as before (ds.fill)
    a, c, side = own.bel, 1.0 - own.pl, rel.lean(tally.votes[(*TARGET, "O")])
    if a > c and side > 0:  # (a tie or more "no" answers, weighed less: the fill as ever, ds.fill)
        assert 1.0 - iv.pl <= c + 1e-9 and iv.bel >= rel.KEEP * a - 1e-9, (own, iv)
    elif a < c and side < 0:
        assert (1.0 - iv.pl) - iv.bel >= (c - a) - 1e-9, (own, iv)


@pytest.mark.parametrize("rule", ["adaptive", "dempster"])
def test_a_tie_whose_floats_round_to_one_half_is_never_acted_on(rule):
    """Found by a fuzzer (round 45): one person's yes, yes, no, no at a weight of 0.999999999
    gives masses that round to exactly [0.5, 0.5] (1 - q^k rounds to 1), and with a threshold of
    0.5 the tie was ALLOWED. Acting needs more belief than disbelief (knowledge.ds.acts)."""
    from agent.reasoner import Status, decide
    from agent.thresholds import Thresholds

    kb = NormKB(rule)
    for answer in (True, True, False, False):
        kb.add_answer("bathroom", "talkLoudly", "P", answer, source="ann", reliability=0.999999999)
    kb.refit()
    assert kb.read.interval("bathroom", "talkLoudly", "P") == Interval(0.5, 0.5)
    d = decide(kb, {"bathroom": 1.0}, thresholds=Thresholds())["talkLoudly"]
    assert d.status is Status.UNCERTAIN and not d.permitted and "a tie" in d.detail
    paper = NormKB("paper")  # the paper's [0.5, 1] is half belief and no disbelief: acted on at 0.5, as before
    paper.add_answer("bathroom", "walk", "P", True)
    paper.add_answer("bathroom", "walk", "P", False)
    assert decide(paper, {"bathroom": 1.0}, thresholds=Thresholds())["walk"].status is Status.ALLOWED
