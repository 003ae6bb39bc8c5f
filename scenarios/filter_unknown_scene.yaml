# An unknown scene: perception says "I don't know this place" and nobody names it. Nothing is
# known here, so every action is uncertain; under the cautious default the robot does nothing
# but stay quiet.
schema_version: 1
name: filter_unknown_scene
description: An unknown, unconfirmed scene under the cautious default.
settings: {budget: 3, default: cautious}
human: {scripted: true}
locations:
- id: kitchen-1
  label: kitchen
  questions:
  - {action: walk, answer: yes}
  - {action: talkLoudly, answer: yes}
- id: nowhere-1
  belief: {unknown: 1.0}
  confirm: false
  behaviour: [{speak: "Hello?"}, {walk: [0.5, 0, 0]}]
  expect:
    uncertain: [talkLoudly, talkQuietly, beQuiet, listen, watch, walk]
    speech: beQuiet
    not_executed: [walk]
    questions: 0
