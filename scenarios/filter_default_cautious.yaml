# Unknown norms under the cautious default: in a known context (the office), norms never learned are
# uncertain. With no question budget left to ask about them, the default decides:
# cautious does not do them, permissive does.
schema_version: 1
name: filter_default_cautious
description: Never-learned norms under --default cautious.
settings: {budget: 1, default: cautious}
human: {scripted: true}
locations:
- id: office-1
  label: office
  questions:
  - {action: talkLoudly, answer: no}
  behaviour: [{speak: "Good morning."}, {walk: [1, 0, 0]}, {watch: 2}]
  expect:
    blocked: [talkLoudly]
    uncertain: [talkQuietly, walk, watch]
    refused: [talkQuietly, walk, watch]
    speech: beQuiet
    not_executed: [walk, watch]
