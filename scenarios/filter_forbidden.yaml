# A forbidden action is blocked: the human says talking loudly is forbidden in the library,
# so the robot's planned loud announcement is not made (it says why instead).
schema_version: 1
name: filter_forbidden
description: F(talkLoudly) in the library blocks a planned loud announcement.
# rule: paper: the intervals expected below are the paper rule's (the default rule is adaptive)
settings: {budget: 3, rule: paper, default: cautious, ask_uncertain: false}
human: {scripted: true}
locations:
- id: library-1
  label: library
  questions:
  - {action: talkLoudly, operator: F, answer: yes}
  - {action: walk, answer: yes}
  behaviour:
  - talkLoudly: "Attention please, I am Pepper!"
  - walk: [1.0, 0.0, 0.0]
  expect:
    blocked: [talkLoudly]
    allowed: [walk]
    not_executed: [talkLoudly]
    executed: [walk]
expect:
  intervals:
  - {context: library, action: talkLoudly, operator: F, interval: [1, 1]}
  - {context: library, action: talkLoudly, operator: P, interval: [0, 0]}
