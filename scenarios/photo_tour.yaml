# A tour over real photos (../shared/data/scenes/places365_rooms, or $NORMBOT_SCENES): at each
# location the simulated Pepper sweeps its head over three photos of a room it has not seen
# (a `pan` clip at 320x240), CBCL-PR predicts before it learns, and a simulated human names the
# place and answers norm questions from the truth table. Before anything is learned the scene
# is unknown; after that the predictions are what CBCL-PR makes of these photos (on this tour:
# bathroom-1 taken for a kitchen, kitchen-2 called unknown; docs/BENCHMARKS.md has the measured
# accuracy over 20 random tours), and the human names every place right, so the labels and the
# norms learned are what is checked.
schema_version: 1
name: photo_tour
description: Three room types, two visits each, over real Places365 photos with EfficientNet-Lite0 features.
# rule: paper: the intervals expected below are the paper rule's (the default rule is adaptive)
settings: {budget: 3, rule: paper, default: cautious, policy: uncertainty, seed: 0, clip_s: 20, fps: 2}
perception: {extractor: efficientnet_lite0}
human: {oracle: truth/places365_rooms.yaml, error_rate: 0.0, seed: 0}
locations:
- id: kitchen-1
  photos: {dataset: places365_rooms, category: kitchen, start: 0, count: 3}
  behaviour: [{speak: "Hello!"}, {watch: 2}]
  expect: {prediction: unknown, label: kitchen}
- id: bathroom-1
  photos: {dataset: places365_rooms, category: bathroom, start: 0, count: 3}
  behaviour: [{speak: "Hello!"}, {watch: 2}]
  expect: {label: bathroom}
- id: bedroom-1
  photos: {dataset: places365_rooms, category: bedroom, start: 0, count: 3}
  behaviour: [{speak: "Hello!"}, {watch: 2}]
  expect: {label: bedroom}
- id: kitchen-2
  photos: {dataset: places365_rooms, category: kitchen, start: 3, count: 3}
  behaviour: [{speak: "Hello!"}, {walk: [1, 0, 0]}]
  expect: {label: kitchen}
- id: bathroom-2
  photos: {dataset: places365_rooms, category: bathroom, start: 3, count: 3}
  behaviour: [{speak: "Hello!"}, {watch: 2}]
  expect: {label: bathroom, blocked: [watch], not_executed: [watch]}   # no camera in a bathroom
- id: bedroom-2
  photos: {dataset: places365_rooms, category: bedroom, start: 3, count: 3}
  behaviour: [{speak: "Hello!"}, {watch: 2}]
  expect: {label: bedroom}
expect:
  intervals:   # from the oracle (scenarios/truth/places365_rooms.yaml), asked at the first visits
  - {context: bathroom, action: watch, operator: P, interval: [0, 0]}
  - {context: kitchen, action: talkLoudly, operator: P, interval: [1, 1]}
