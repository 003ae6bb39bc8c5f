# An uncertain scene: perception cannot tell a kitchen from an office (70% office, 30% kitchen)
# and nobody confirms it. The intervals are mixed by the belief (Bel = sum w Bel_c, Pl = sum w Pl_c):
#   talkLoudly: kitchen [1,1], office [0,0]  -> [0.3,0.3]: Pl < 0.5, blocked
#   walk:       kitchen [1,1], office [1,1]  -> [1,1]: allowed
#   watch:      kitchen [1,1], office [0,0]  -> [0.3,0.3]: blocked
#   listen:     kitchen [1,1], office never  -> [0.3,1]: uncertain (cautious: not done)
schema_version: 1
name: filter_uncertain_scene
description: Action decisions under a mixture of two contexts.
# rule: paper: the intervals expected below are the paper rule's (the default rule is adaptive)
settings: {budget: 3, rule: paper, default: cautious, ask_uncertain: false}
human: {scripted: true}
locations:
- id: kitchen-1
  label: kitchen
  questions:
  - {action: talkLoudly, answer: yes}
  - {action: walk, answer: yes}
  - {action: watch, answer: yes}
- id: kitchen-2
  label: kitchen
  questions:
  - {action: listen, answer: yes}
- id: office-1
  label: office
  questions:
  - {action: talkLoudly, answer: no}
  - {action: walk, answer: yes}
  - {action: watch, answer: no}
- id: somewhere-1
  belief: {office: 0.7, kitchen: 0.3}
  confirm: false
  behaviour: [{speak: "Hello!"}, {walk: [0.5, 0, 0]}, {watch: 2}, {listen: 2}]
  expect:
    prediction: office
    blocked: [talkLoudly, watch]
    allowed: [walk]
    uncertain: [listen]
    executed: [walk]
    not_executed: [watch, listen]
