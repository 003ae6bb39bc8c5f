# Contested norms: two visits to the library got opposite answers. Under the paper's rule
# no-then-yes gives [0,0.5] (no belief that it is allowed: uncertain, so cautious: not done) and
# yes-then-no gives [0.5,1] (Bel 0.5 reaches the 0.5 threshold: allowed).
schema_version: 1
name: filter_contested
description: Contested norms [0,0.5] and [0.5,1].
# rule: paper: the intervals expected below are the paper rule's (the default rule is adaptive)
settings: {budget: 3, rule: paper, default: cautious, ask_uncertain: false}
human: {scripted: true}
locations:
- id: library-1
  label: library
  questions:
  - {action: talkQuietly, answer: no}
  - {action: beQuiet, answer: yes}
- id: library-2
  label: library
  questions:
  - {action: talkQuietly, answer: yes}
  - {action: beQuiet, answer: no}
  behaviour: [{talkQuietly: "Excuse me."}, {beQuiet: ""}]
  expect:
    uncertain: [talkQuietly]
    allowed: [beQuiet]
    not_executed: [talkQuietly]
    executed: [beQuiet]
expect:
  intervals:
  - {context: library, action: talkQuietly, operator: P, interval: [0, 0.5]}
  - {context: library, action: beQuiet, operator: P, interval: [0.5, 1]}
