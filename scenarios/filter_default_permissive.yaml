# Unknown norms under the permissive default: in a known context (the office), norms never learned are
# uncertain. With no question budget left to ask about them, the default decides:
# cautious does not do them, permissive does.
schema_version: 1
name: filter_default_permissive
description: Never-learned norms under --default permissive.
settings: {budget: 1, default: permissive}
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
    permitted: [talkQuietly, walk, watch]
    speech: talkQuietly
    executed: [walk, watch]
