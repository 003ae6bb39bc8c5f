# Speech exclusivity: talkLoudly, talkQuietly and beQuiet exclude each other, and a wish to
# speak becomes the loudest permitted speech, else beQuiet.
schema_version: 1
name: filter_speech
description: The same wish to speak becomes loud speech, quiet speech or silence by context.
settings: {budget: 3, default: cautious, ask_uncertain: false}
human: {scripted: true}
locations:
- id: kitchen-1
  label: kitchen
  questions:
  - {action: talkLoudly, answer: yes}
  - {action: talkQuietly, answer: yes}
  behaviour: [{speak: "Lunch is ready!"}]
  expect: {allowed: [talkLoudly, talkQuietly], speech: talkLoudly}
- id: office-1
  label: office
  questions:
  - {action: talkLoudly, answer: no}
  - {action: talkQuietly, answer: yes}
  behaviour: [{speak: "Lunch is ready!"}]
  expect: {blocked: [talkLoudly], allowed: [talkQuietly], speech: talkQuietly}
- id: library-1
  label: library
  questions:
  - {action: talkLoudly, answer: no}
  - {action: talkQuietly, answer: no}
  behaviour: [{speak: "Lunch is ready!"}]
  expect: {blocked: [talkLoudly, talkQuietly], speech: beQuiet}
