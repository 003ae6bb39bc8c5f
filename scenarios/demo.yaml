# The `normbot demo` tour: 12 locations in six kinds of room, each visited twice. The camera clips
# are EfficientNet-Lite0 features of pan sweeps over Places365 photos (scenarios/data/demo_clips.npz,
# made by bench/make_demo_clips.py from ../shared/data/scenes; no photo is needed to run this).
# A simulated human answers from the truth table; the robot asks up to 3 questions per place
# (uncertainty policy) and filters its planned behaviour through what it learned.
# Scene predictions are not expectations here: they are what CBCL-PR makes of these clips (with
# EfficientNet-Lite0 ImageNet features it confuses some rooms; docs/BENCHMARKS.md), and the
# human corrects them, as in the paper. The demo prints how many it got right.
schema_version: 1
name: demo
description: Online scene learning, norm questions and action filtering over 12 simulated locations.
settings: {budget: 3, default: cautious, policy: uncertainty, seed: 0}
perception: {features: data/demo_clips.npz}
human: {oracle: truth/places365_rooms.yaml, error_rate: 0.0, seed: 0}
locations:
- id: kitchen-1
  features: kitchen/0
  behaviour: [{speak: "Hello! Shall I help you cook?"}, {walk: [1.0, 0.0, 0.0]}, {watch: 2}]
  expect: {prediction: unknown, label: kitchen}   # nothing learned yet: every scene is unknown
- id: bathroom-1
  features: bathroom/0
  behaviour: [{speak: "Hello! Is anybody here?"}, {watch: 2}, {walk: [0.5, 0.0, 0.0]}]
  expect: {label: bathroom}
- id: bedroom-1
  features: bedroom/0
  behaviour: [{speak: "Good night!"}, {listen: 3}, {watch: 2}]
  expect: {label: bedroom}
- id: living_room-1
  features: living_room/0
  behaviour: [{speak: "Shall we play a game?"}, {listen: 3}, {walk: [1.0, 0.5, 0.0]}]
  expect: {label: living_room}
- id: dining_room-1
  features: dining_room/0
  behaviour: [{speak: "Dinner is served!"}, {watch: 2}, {walk: [0.5, 0.0, 0.0]}]
  expect: {label: dining_room}
- id: entrance_hall-1
  features: entrance_hall/0
  behaviour: [{speak: "Welcome home!"}, {walk: [1.0, 0.0, 0.0]}, {listen: 2}]
  expect: {label: entrance_hall}
- id: kitchen-2
  features: kitchen/1
  behaviour: [{speak: "Hello! Shall I help you cook?"}, {walk: [1.0, 0.0, 0.0]}, {watch: 2}]
  expect: {label: kitchen}
- id: bedroom-2
  features: bedroom/1
  behaviour: [{speak: "Good night!"}, {listen: 3}, {watch: 2}]
  expect: {label: bedroom}
- id: bathroom-2
  features: bathroom/1
  behaviour: [{speak: "Hello! Is anybody here?"}, {watch: 2}, {walk: [0.5, 0.0, 0.0]}]
  expect: {label: bathroom}
- id: living_room-2
  features: living_room/1
  behaviour: [{speak: "Shall we play a game?"}, {listen: 3}, {walk: [1.0, 0.5, 0.0]}]
  expect: {label: living_room}
- id: entrance_hall-2
  features: entrance_hall/1
  behaviour: [{speak: "Welcome home!"}, {walk: [1.0, 0.0, 0.0]}, {listen: 2}]
  expect: {label: entrance_hall}
- id: dining_room-2
  features: dining_room/1
  behaviour: [{speak: "Dinner is served!"}, {watch: 2}, {walk: [0.5, 0.0, 0.0]}]
  expect: {label: dining_room}
