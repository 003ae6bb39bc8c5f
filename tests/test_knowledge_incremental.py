"""The adaptive rule refits incrementally (issue 16, item 2): on counts kept answer by answer,
never rescanning the history, from the prior and from the held estimates. Its intervals must
match a full batch fit of the same evidence within 1e-3 (or hold a better fixed point of the EM),
however the evidence came in: place by place with a refit after each, through merges, with norm
packs, across save and load.
And a load must not read the evidence log's history at all.
"""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from knowledge import NormKB
from knowledge.evidence import EvidenceLog
from knowledge.reliability import estimate, intervals
from knowledge.operations import merge

CONTEXTS = ("kitchen", "office", "library", "bedroom")
ACTIONS = ("talkLoudly", "walk", "watch")


def close(kb: NormKB, tol: float = 1e-3) -> None:
    """The KB's norms are those of a batch fit of all its evidence from the prior, within `tol`;
    or the KB holds a fixed point of the EM that fits the answers better than the batch fit's
    (the basin it was in, which a fit from the prior missed), and never a worse one."""
    tally = kb.read.tally()
    ref, held = estimate(tally, kb.rule.prior), kb.read.estimates()
    assert held.log_posterior >= ref.log_posterior - 1e-6
    if held.log_posterior > ref.log_posterior + 1e-6:
        return
    want = intervals(tally, ref, base_rate=kb.rule.base_rate)
    assert set(kb.view.norms) == set(want)
    for key, iv in want.items():
        got = kb.view.norms[key]
        assert abs(got.bel - iv.bel) <= tol and abs(got.pl - iv.pl) <= tol, (key, got, iv)


def world(seed: int) -> dict:
    rng = random.Random(seed)
    return {(c, a): rng.random() < 0.6 for c in CONTEXTS for a in ACTIONS}


def count_fits(monkeypatch) -> tuple[list, object]:
    """(a list that grows by one at every full EM the KB's rule runs, the real `estimate`)."""
    from knowledge import rules

    fits: list = []
    real = rules.rel.estimate
    monkeypatch.setattr(rules.rel, "estimate", lambda *args, **kw: fits.append(1) or real(*args, **kw))
    return fits, real


@st.composite
def histories(draw):
    """Places visited by people of unequal care (error 0.02 to 0.3), in chunks (one refit per place)."""
    seed = draw(st.integers(0, 10_000))
    errors = draw(st.lists(st.sampled_from([0.02, 0.1, 0.2, 0.3]), min_size=1, max_size=3))
    places = draw(st.integers(1, 25))
    return seed, errors, places


def visit(kb: NormKB, rng: random.Random, truth: dict, errors: list[float], place: int) -> None:
    context = rng.choice(CONTEXTS)
    who = rng.randrange(len(errors))
    for action in rng.sample(ACTIONS, rng.randint(1, len(ACTIONS))):
        op = rng.choice("PPF")
        holds = truth[(context, action)] if op == "P" else not truth[(context, action)]
        answer = holds if rng.random() >= errors[who] else not holds
        kb.add_answer(context, action, op, answer, source=f"person{who}", location=f"{context}-{place}")
    kb.refit()  # what ask_norms does after each place


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(histories())
def test_refitting_place_by_place_matches_a_batch_fit(history):
    seed, errors, places = history
    rng, truth = random.Random(seed), world(seed)
    kb = NormKB("adaptive")
    for place in range(places):
        visit(kb, rng, truth, errors, place)
        close(kb)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(histories(), histories(), st.booleans())
def test_merges_packs_and_a_reload_match_a_batch_fit_too(tmp_path, one, two, with_pack):
    truth = world(one[0])
    kbs = []
    for seed, errors, places in (one, two):
        rng = random.Random(seed)
        kb = NormKB("adaptive")
        if with_pack:
            pack = tmp_path / "pack.yaml"
            pack.write_text("schema_version: 1\nkind: normbot-norm-pack\nname: house\nnorms:\n"
                            "- {context: kitchen, action: walk, operator: P, interval: [0.6, 1.0]}\n"
                            "- {context: library, action: talkLoudly, operator: F, value: true}\n")
            kb.load_pack(pack)
        for place in range(places):
            visit(kb, rng, truth, errors, place)
        kbs.append(kb)
    merged = merge(kbs[0], kbs[1])
    close(merged)
    path = tmp_path / "kb.yaml"
    merged.save(path)
    back = NormKB.load(path)
    close(back)
    rng = random.Random(one[0] + 1)
    back.write_ahead(path)
    visit(back, rng, truth, one[1], 99)  # the session goes on, after the reload
    close(back)


def test_a_load_and_a_place_read_nothing_of_the_logs_history(tmp_path, monkeypatch):
    """Start-up and the per-place work (answers, refit, decisions, save) never read the records
    before the snapshot's mark: the cost a robot pays does not grow with what it was told."""
    from agent.reasoner import decide
    from dialogue import ScriptedChannel, UncertaintyPolicy, ask_norms

    path = tmp_path / "kb.yaml"
    kb = NormKB("adaptive")
    rng, truth = random.Random(3), world(3)
    for place in range(40):
        visit(kb, rng, truth, [0.05, 0.2], place)
    kb.save(path)

    def no_history(self):
        if self._base:
            raise AssertionError("read the evidence log's history")

    monkeypatch.setattr(EvidenceLog, "_read_all", no_history)
    back = NormKB.load(path)
    back.write_ahead(path)
    channel = ScriptedChannel(["yes", "no", "yes", "no"])
    asked = ask_norms(channel, back, "kitchen", UncertaintyPolicy(), budget=3, location="kitchen-new")
    assert len(asked) == 3 and len(back) == len(kb) + 3
    decide(back, {"kitchen": 1.0})
    back.save(path)
    again = NormKB.load(path)
    assert len(again) == len(kb) + 3 and again.view.norms == back.view.norms
    monkeypatch.undo()
    assert again.verify() == []


@pytest.mark.parametrize("sources", [1, 3])
def test_a_warm_refit_of_unchanged_counts_changes_nothing(sources):
    kb = NormKB("adaptive")
    rng, truth = random.Random(sources), world(sources)
    for place in range(20):
        visit(kb, rng, truth, [0.1] * sources, place)
    before = dict(kb.view.norms), kb.read.estimates()
    kb.refit()
    assert dict(kb.view.norms) == before[0] and kb.read.estimates() is before[1]


def test_a_kb_whose_norms_are_all_but_certain_saves_and_loads(tmp_path):
    """The posteriors of near-certain norms are sums of floats that may pass 1 by an ulp; the
    snapshot holds them in [0, 1], so the next start-up reads it (found by bench/lifelong.py)."""
    kb = NormKB("adaptive")
    for c in range(60):
        for a in ACTIONS:
            for k in range(25):
                kb.add_answer(f"ctx{c}", a, "P", True, source=("ann", "bob")[k % 2])
            for k in range(c % 5 + (c // 5) % 4):  # obligations in doubt: P(allowed) and P(required) both sizeable
                kb.add_answer(f"ctx{c}", a, "O", k < c % 5, source=("ann", "bob", "cat")[k % 3])
    kb.refit()
    assert all(0.0 <= p <= 1.0 for p in kb.read.estimates().posterior.values())
    kb.save(tmp_path / "kb.yaml")
    back = NormKB.load(tmp_path / "kb.yaml")
    assert back.view.norms == kb.view.norms and back.verify() == []


def test_a_place_in_a_large_kb_refits_only_its_changed_pairs(monkeypatch):
    """Issue 30, item 6: in a KB of 6,000 answers a place's three answers move the estimates by
    less than incremental.MOVE, so the refit redoes only the changed pairs' E-step (no full EM,
    no pass over every norm), and every interval still is within 1e-3 of a full batch fit, and
    exactly what the held estimates give (`view.check`)."""
    from knowledge import PEPPER_ACTIONS

    rng = random.Random(11)
    kb = NormKB("adaptive")
    truth = {}
    people = {"ann": 0.05, "bob": 0.2}
    for i in range(6000):
        c, a = f"ctx{rng.randrange(300)}", rng.choice(PEPPER_ACTIONS)
        p = truth.setdefault((c, a), rng.random() < 0.7)
        who = ("ann", "bob")[i % 2]
        kb.add_answer(c, a, "P", p if rng.random() >= people[who] else not p, source=who)
    kb.refit()
    full, _ = count_fits(monkeypatch)
    for place in range(6):
        c = f"ctx{rng.randrange(300)}"
        for a in rng.sample(PEPPER_ACTIONS, 3):
            kb.add_answer(c, a, "P", truth.get((c, a), True), source="ann", location=f"{c}-{place}")
        kb.refit()
        assert kb.view.check() == []
        tally = kb.read.tally()
        want = intervals(tally, estimate(tally, kb.rule.prior, start=kb.read.estimates()), base_rate=True)
        assert set(want) == set(kb.view.norms)
        assert max(max(abs(kb.view.norms[k].bel - iv.bel), abs(kb.view.norms[k].pl - iv.pl))
                   for k, iv in want.items()) <= 1e-3
    assert len(full) < 6  # the estimates moved too little for most places to need a full fit
    assert kb.read.estimates().latest_source == "ann"


@pytest.mark.parametrize("rule", ["dempster", "paper"])
def test_a_folding_rules_estimates_are_held_between_places(rule, tmp_path, monkeypatch):
    """A folding rule reports estimates (and the question policy reads them) but weighs no norm
    with them. They are held from one place's end to the next as a refitting rule's are, so the
    next question costs the same at any size of KB (bench/question_cost.py): no EM runs while a
    place's answers come in, and a place's end refits incrementally. The snapshot holds them, as a
    refitting rule's (a save refits first, so they fit the counts stored): after a load the first
    question fits nothing (it fitted them afresh, an EM over every pair: 3.3 s at 100,000
    answers, bench/kb_session.py --rule dempster). Its norms are the folds' whatever the
    estimates."""
    from dialogue import ScriptedChannel, UncertaintyPolicy, ask_norms

    kb = NormKB(rule)
    rng, truth = random.Random(5), world(5)
    for place in range(30):
        visit(kb, rng, truth, [0.05, 0.2], place)
    norms = dict(kb.view.norms)
    tally = kb.read.tally()
    held = kb.read.estimates()
    ref = estimate(tally)
    assert abs(held.error("person1") - ref.error("person1")) < 0.01  # the place-by-place fit is the batch fit's

    fits, _ = count_fits(monkeypatch)
    channel = ScriptedChannel(["yes", "no", "yes"])
    ask_norms(channel, kb, "kitchen", UncertaintyPolicy(), budget=3, location="kitchen-new")
    assert len(fits) <= 1  # at most the place's end, never one per question
    assert all(kb.view.norms[k] == iv for k, iv in norms.items() if k[0] != "kitchen")  # norms: the folds'
    kb.save(tmp_path / "kb.yaml")
    fits.clear()
    back = NormKB.load(tmp_path / "kb.yaml")
    assert fits == []  # a load fits nothing
    back.write_ahead(tmp_path / "kb.yaml")
    assert back.read.estimates().error("person1") == kb.read.estimates().error("person1")  # as saved
    assert fits == []  # the first reading after the load fits nothing
    ask_norms(ScriptedChannel(["no", "yes", "yes"]), back, "office", UncertaintyPolicy(), budget=3, location="office-new")
    assert len(fits) <= 1  # at most the place's end
    assert back.read.estimates().error("person1") == pytest.approx(kb.read.estimates().error("person1"), abs=0.01)
    back.add_answer("office", "walk", "P", True, source="person0")  # `normbot kb answer`: load, answer, save
    back.save(tmp_path / "kb.yaml")
    fits.clear()
    again = NormKB.load(tmp_path / "kb.yaml")
    assert again.view.norms == back.view.norms and again.verify() == []
    assert again.read.estimates().error("person1") == back.read.estimates().error("person1") and fits == []


def test_the_first_place_after_a_load_refits_incrementally_too(tmp_path):
    """The statistics' sums are saved (incremental.FitStats.stored; a snapshot read whole rebuilds
    them from its estimates, held_stats), so the first refit after a load costs its changed pairs,
    not a full EM, and gives what the KB that never stopped gives."""
    from knowledge import PEPPER_ACTIONS

    rng = random.Random(11)
    kb = NormKB("adaptive")
    truth = {}
    for i in range(6000):
        c, a = f"ctx{rng.randrange(300)}", rng.choice(PEPPER_ACTIONS)
        p = truth.setdefault((c, a), rng.random() < 0.7)
        who = ("ann", "bob")[i % 2]
        kb.add_answer(c, a, "P", p if rng.random() >= (0.05, 0.2)[i % 2] else not p, source=who)
    kb.refit()
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    back.write_ahead(path)
    c = f"ctx{rng.randrange(300)}"
    for a in rng.sample(PEPPER_ACTIONS, 3):
        for one in (kb, back):
            one.add_answer(c, a, "P", truth.get((c, a), True), source="ann", location=f"{c}-new", evidence_id=f"new-{a}")
    fulls = kb.view.full_fits
    kb.refit()
    back.refit()
    assert kb.view.full_fits == fulls and back.view.full_fits == 0  # both incremental
    assert back.read.estimates().error("bob") == kb.read.estimates().error("bob")
    assert set(back.view.norms) == set(kb.view.norms)
    assert max(max(abs(back.view.norms[k].bel - iv.bel), abs(back.view.norms[k].pl - iv.pl))
               for k, iv in kb.view.norms.items()) <= 1e-12
    assert back.view.check() == [] and back.verify() == []


def test_a_full_refit_after_places_reads_only_the_changed_pairs_counts(monkeypatch):
    """A full refit after a place (its step moved the estimates too much) fits the problem that
    `FitStats.whole` puts together from the last full fit's arrays and the changed pairs' as the
    step built them: the very arrays `whole_problem` builds from every count, so the very
    estimates, place after place, with new pairs, obligations, answers of a reliability of their
    own and a new person (after the others: joined where their name sorts last, else a problem
    built afresh)."""
    import numpy as np

    from knowledge import PEPPER_ACTIONS
    from knowledge import estimator

    rng = random.Random(5)
    kb = NormKB("adaptive")
    contexts = [f"ctx{i}" for i in range(25)]
    built = []
    real = estimator.whole_problem
    monkeypatch.setattr(estimator, "whole_problem", lambda tally: built.append(1) or real(tally))
    joined = full = new_person = 0
    for place in range(40):
        c = rng.choice(contexts) if rng.random() < 0.8 else f"new{place}"
        who = "cat" if place == 30 else rng.choice(("ann", "bob"))
        for a in rng.sample(PEPPER_ACTIONS, 3):
            kb.add_answer(c, a, rng.choice("PPFO"), rng.random() < 0.7, source=who,
                          reliability=None if who == "cat" else rng.choice((None,) * 5 + (0.9,)),
                          location=f"{c}-{place}")
        view, whole = kb.view, None
        if view._stats is not None:
            newcomer = bool(set(view.tally.claims) - set(view._stats.sources))
            new_person += newcomer
            view._stats.step(view.tally, view._changed)  # a new person: after the others (FitStats._extend)
            view._changed = set()
            whole = view._stats.whole(view.tally)
            if view._stats.sources != sorted(view.tally.claims):
                assert whole is None  # not in order: a problem built afresh
            else:  # in order (a new person whose name sorts last, too): the very arrays
                assert whole is not None
                ref, sources, pairs = real(view.tally)
                assert (whole[1], whole[2]) == (sources, pairs)
                got = whole[0]
                for field in ("pair_of", "src", "fixed", "n", "match", "estimated", "asked_o", "answers",
                              "bounds"):
                    assert np.array_equal(getattr(got, field), getattr(ref, field)), field
                assert all(np.array_equal(x, y) for x, y in zip(got.fixed_logs, ref.fixed_logs))
                joined += 1
        before, fits = len(built), view.full_fits
        kb.refit()
        if whole is not None and view.full_fits > fits:
            assert len(built) == before  # the full refit took the joined problem
            full += 1
    assert joined >= 30 and full >= 10 and new_person >= 1


def _two_people(n: int, contexts: int) -> tuple[random.Random, NormKB, dict]:
    """A KB of `n` P answers from ann (wrong 5 in 100) and bob (20 in 100), refitted."""
    from knowledge import PEPPER_ACTIONS

    rng = random.Random(3)
    kb = NormKB("adaptive")
    truth: dict = {}
    for i in range(n):
        c, a = f"ctx{rng.randrange(contexts)}", rng.choice(PEPPER_ACTIONS)
        p = truth.setdefault((c, a), rng.random() < 0.7)
        kb.add_answer(c, a, "P", p if rng.random() >= (0.05, 0.2)[i % 2] else not p, source=("ann", "bob")[i % 2])
    kb.refit()
    return rng, kb, truth


def test_two_newcomers_who_answer_as_mirrors_are_refitted_with_everyone():
    """Review of the local refit: two people first heard together, each answering the opposite
    of the other on new pairs, were fitted at one shared rate (0.32, then 0.35; norms [0.23,
    0.77]) where a full refit finds that the answers cannot tell whom to trust (0.5 each, norms
    [0, 1]): starts that give both one rate never reach the fits that trust one of them. Only
    one person's rate is refitted alone."""
    from knowledge import PEPPER_ACTIONS

    rng, kb, _ = _two_people(20000, 1500)
    for place in range(4):
        c, acts = f"fresh{place}", rng.sample(PEPPER_ACTIONS, 4)
        for j, a in enumerate(acts):
            kb.add_answer(c, a, "P", j % 2 == 0, source="xan", location=c)
            kb.add_answer(c, a, "P", j % 2 != 0, source="yuk", location=c)
        kb.refit()
        held = kb.read.estimates()
        full = estimate(kb.read.tally(), kb.rule.prior, start=held)
        assert held.error("xan") == pytest.approx(full.error("xan"), abs=1e-6)
        assert held.log_posterior >= full.log_posterior - 1e-6
    assert held.error("xan") == held.error("yuk") == 0.5 and kb.view.norms[(c, acts[0], "P")] == (0.0, 1.0)
    assert kb.view.local_fits == 0


@pytest.mark.parametrize("newcomer_error", [0.1, 0.95])
def test_a_new_persons_places_refit_their_own_pairs_only(monkeypatch, tmp_path, newcomer_error):
    """Flat in history (round 48): a person first heard by a large KB moves their own error rate
    at every place, and every such place ran a full EM over every pair (0.4-0.8 s at 100,000
    answers, bench/kb_session.py). Their rate is now fitted over their own pairs, the others' and
    the base rates held (incremental.FitStats.local): no full EM, and every interval within 1e-3
    of a full refit warm from the held estimates; a contrary newcomer (wrong 95 times in 100) is
    found as one, as the full refit finds them; a save and a load keep what it gave."""
    from knowledge import PEPPER_ACTIONS

    rng, kb, truth = _two_people(20000, 1500)
    full, real = count_fits(monkeypatch)
    for place in range(8):
        c = f"ctx{rng.randrange(1500)}"
        for a in rng.sample(PEPPER_ACTIONS, 3):
            right = truth.setdefault((c, a), True)
            kb.add_answer(c, a, "P", right if rng.random() >= newcomer_error else not right, source="abe",
                          location=f"{c}-{place}")
        kb.refit()
        assert kb.view.check() == []
        tally = kb.read.tally()
        ref = real(tally, kb.rule.prior, start=kb.read.estimates())
        want = intervals(tally, ref, base_rate=True)
        assert set(want) == set(kb.view.norms)
        assert max(max(abs(kb.view.norms[k].bel - iv.bel), abs(kb.view.norms[k].pl - iv.pl))
                   for k, iv in want.items()) <= 1e-3
        held = kb.read.estimates()
        assert abs(held.error("abe") - ref.error("abe")) < 0.01 and held.sources["abe"].estimated
    assert (kb.read.estimates().error("abe") > 0.5) == (newcomer_error > 0.5)  # after 24 answers
    # (the base rates and the others' rates drift a little with every place, and a full refit
    # takes them back when they have moved by MOVE: at most once here, twice for the contrary
    # newcomer, whose answers turn the pairs' posteriors further)
    assert len(full) <= (1 if newcomer_error < 0.5 else 2) and kb.view.local_fits >= 6
    fulls = len(full)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    assert back.read.estimates().error("abe") == kb.read.estimates().error("abe")
    assert dict(back.view.norms) == dict(kb.view.norms)
    c = f"ctx{rng.randrange(1500)}"
    for kbx in (kb, back):  # the place after the load: the stored sums, a person first heard since them
        kbx.add_answer(c, "walk", "P", True, source="cid", evidence_id="e-cid", location=f"{c}-9")
        kbx.refit()
    assert back.read.estimates().error("cid") == pytest.approx(kb.read.estimates().error("cid"), abs=1e-6)
    assert back.view.local_fits == 1 and len(full) == fulls


def _abe_place(kb: NormKB, truth: dict, c: str, k: int) -> None:
    """abe's k-th place: three P answers in context c, every fifth place wrong, then a refit."""
    for a in ("walk", "listen", "watch"):
        right = truth.setdefault((c, a), True)
        kb.add_answer(c, a, "P", right if k % 5 else not right, source="abe", location=f"{c}-{k}")
    kb.refit()


def test_a_returning_person_after_a_load_refits_their_own_pairs_only(monkeypatch, tmp_path):
    """Flat in history (round 49): a person with few answers came back after a start-up, and
    their first place was a full EM over every pair (`kb answer` loads the KB at every call: 3 s
    per answer at 100,000 answers), because their earlier pairs lay in contexts the load had not
    read. The snapshot's head now lists each such person's contexts (`fit.places`), so their
    rate is fitted over their own pairs (incremental.FitStats.local), reading only those
    contexts: no full EM, the same estimates as the KB that was never saved, every interval
    within 1e-3 of a full refit."""
    rng, kb, truth = _two_people(20000, 1500)
    full, real = count_fits(monkeypatch)

    def place(kbx: NormKB, c: str, k: int) -> None:
        _abe_place(kbx, truth, c, k)

    for k in range(4):
        place(kb, f"ctx{rng.randrange(1500)}", k)
    path = tmp_path / "kb.yaml"
    kb.save(path)
    fulls = len(full)
    back = NormKB.load(path)
    shards = back.view.shards
    unread = len(shards.raw)
    assert back.read.estimates().error("abe") == kb.read.estimates().error("abe")
    c = f"ctx{rng.randrange(1500)}"
    for kbx in (kb, back):
        place(kbx, c, 7)
    assert len(full) == fulls and back.view.local_fits == 1  # abe's own pairs, no full EM
    abe_contexts = {p[0] for p in kb.read.tally().pairs if any(k[2] == "abe" for k in kb.read.tally().pairs[p])}
    assert unread - len(shards.raw) <= len(abe_contexts)  # only their contexts were read
    assert back.read.estimates().error("abe") == pytest.approx(kb.read.estimates().error("abe"), abs=1e-9)
    tally = back.read.tally()  # (reads the rest)
    ref = real(tally, back.rule.prior, start=back.read.estimates())
    want = intervals(tally, ref, base_rate=True)
    assert max(max(abs(back.view.norms[k].bel - iv.bel), abs(back.view.norms[k].pl - iv.pl))
               for k, iv in want.items()) <= 1e-3
    old = NormKB.load(path)  # as a file of round 48 reads (its head lists no places): a full refit, as then
    old.view.stored_stats().places.clear()
    fulls = len(full)
    place(old, c, 7)
    assert len(full) == fulls + 1 and old.view.local_fits == 0
    assert old.read.estimates().error("abe") == pytest.approx(kb.read.estimates().error("abe"), abs=1e-3)


def test_a_person_past_local_contexts_is_not_listed_and_is_refitted_with_everyone(monkeypatch, tmp_path):
    """Review of round 49: the head's `fit.places` listed every context of each person with at
    most LOCAL_PAIRS answers, a listing that grew with the answers (25,446 names for 30 people
    in a KB of 30,000 answers: 0.25 s more per load). A person is now listed only while their
    contexts are at most LOCAL_CONTEXTS; one who passes it leaves the listing for good, and
    their first place after a load is a full refit, with the estimates of the KB never saved."""
    from knowledge import incremental

    monkeypatch.setattr(incremental, "LOCAL_CONTEXTS", 3)
    rng, kb, truth = _two_people(20000, 1500)
    full, _ = count_fits(monkeypatch)

    def place(kbx: NormKB, c: str, k: int) -> None:
        _abe_place(kbx, truth, c, k)

    contexts = [f"ctx{c}" for c in rng.sample(range(1500), 5)]
    for k, c in enumerate(contexts[:3]):
        place(kb, c, k)
    assert kb.view.fit_stats().places["abe"] == set(contexts[:3])
    place(kb, contexts[3], 3)
    assert "abe" not in kb.view.fit_stats().places  # four contexts: past the cap
    place(kb, contexts[0], 4)  # back in a listed context: still out (it left for good)
    assert "abe" not in kb.view.fit_stats().places
    path = tmp_path / "kb.yaml"
    kb.save(path)
    back = NormKB.load(path)
    assert "abe" not in back.view.stored_stats().places
    assert all(len(c) <= 3 for c in back.view.stored_stats().places.values())
    fulls = len(full)
    place(kb, contexts[4], 7)
    fulls_kb = len(full) - fulls
    place(back, contexts[4], 7)
    assert back.view.local_fits == 0 and len(full) - fulls - fulls_kb == 1  # after the load: a full refit
    assert back.read.estimates().error("abe") == pytest.approx(kb.read.estimates().error("abe"), abs=1e-3)
