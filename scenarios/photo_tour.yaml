# A tour over real photos (../shared/data/scenes/places365_rooms, or $NORMBOT_SCENES): at each
# location the simulated Pepper sweeps its head over three photos of a room it has not seen
# (a `pan` clip at 320x240), CBCL-PR predicts before it learns, and a simulated human names the
# place and answers norm questions from the truth table. First visits must be "unknown";
# revisits (other photos of the same kind of room) must be recognised.
schema_version: 1
name: photo_tour
description: Three room types, two visits each, over real Places365 photos with EfficientNet-Lite0 features.
settings: {budget: 3, default: cautious, policy: uncertainty, seed: 0, clip_s: 20, fps: 2}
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
  expect: {prediction: unknown, label: bathroom}
- id: bedroom-1
  photos: {dataset: places365_rooms, category: bedroom, start: 0, count: 3}
  behaviour: [{speak: "Hello!"}, {watch: 2}]
  expect: {prediction: unknown, label: bedroom}
- id: kitchen-2
  photos: {dataset: places365_rooms, category: kitchen, start: 3, count: 3}
  behaviour: [{speak: "Hello!"}, {walk: [1, 0, 0]}]
  expect: {prediction: kitchen}
- id: bathroom-2
  photos: {dataset: places365_rooms, category: bathroom, start: 3, count: 3}
  behaviour: [{speak: "Hello!"}, {watch: 2}]
  expect: {prediction: bathroom}
- id: bedroom-2
  photos: {dataset: places365_rooms, category: bedroom, start: 3, count: 3}
  behaviour: [{speak: "Hello!"}, {watch: 2}]
  expect: {prediction: bedroom}
