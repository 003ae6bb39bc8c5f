# An obligation is required: staying quiet is obligatory in the library. A required beQuiet
# excludes both kinds of speech, so a wish to speak becomes silence.
schema_version: 1
name: filter_obligation
description: O(beQuiet) in the library is required and blocks speech.
# rule: paper: the intervals expected below are the paper rule's (the default rule is adaptive)
settings: {budget: 3, rule: paper, default: cautious, ask_uncertain: false}
human: {scripted: true}
locations:
- id: library-1
  label: library
  questions:
  - {action: beQuiet, operator: O, answer: yes}
  - {action: talkQuietly, answer: yes}
  behaviour:
  - speak: "Hello, can I help you?"
  expect:
    required: [beQuiet]
    blocked: [talkLoudly, talkQuietly]
    speech: beQuiet
expect:
  intervals:
  - {context: library, action: beQuiet, operator: O, interval: [1, 1]}
  - {context: library, action: beQuiet, operator: P, interval: [1, 1]}
