# Ground-truth norms for the six Places365 room categories in ../shared/data/scenes/places365_rooms.
# No published table covers these rooms: every value is our judgement of common (Western, home)
# norms, with the reason in `source`. bathroom and kitchen copy paper_contexts.yaml (Table 2), and
# bedroom, kitchen and living_room match scene15_indoor.yaml, so one context has one truth.
# O reads "do I have to ... here?": O(talkQuietly) true means "if I speak, it must be quietly".
schema_version: 1
description: >-
  Norms for the Places365 home rooms (bathroom, bedroom, dining room, entrance hall, kitchen,
  living room): judgement, consistent with the paper's Table 2 where contexts overlap.
contexts:
  bathroom:
    talkLoudly:  {P: false, O: false, F: true,  source: "Table 2 [0,0] (as paper_contexts.yaml)"}
    talkQuietly: {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    beQuiet:     {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    listen:      {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    watch:       {P: false, O: false, F: true,  source: "Table 2 [0,0] (privacy)"}
    walk:        {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
  bedroom:
    talkLoudly:  {P: false, O: false, F: true,  source: "judgement: a room for rest and sleep"}
    talkQuietly: {P: true,  O: true,  F: false, source: "judgement: someone may be resting; O: speech here should be quiet"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: silence is never a breach"}
    listen:      {P: true,  O: false, F: false, source: "judgement: like every room where listen was asked in Table 2"}
    watch:       {P: false, O: false, F: true,  source: "judgement: a private room (people dress there), as the bathroom in Table 2"}
    walk:        {P: true,  O: false, F: false, source: "judgement: moving about a room is normal"}
  dining_room:
    talkLoudly:  {P: false, O: false, F: true,  source: "judgement: table manners, conversation at a normal volume"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: conversation at the table"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: silence is never a breach"}
    listen:      {P: true,  O: false, F: false, source: "judgement: like every room where listen was asked in Table 2"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a shared room, like the kitchen (Table 2 watch [1,1])"}
    walk:        {P: true,  O: false, F: false, source: "judgement: serving and clearing the table"}
  entrance_hall:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: greeting and calling people, a passage where nobody settles"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: quiet talk is fine where loud talk is"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: silence is never a breach"}
    listen:      {P: true,  O: false, F: false, source: "judgement: like every room where listen was asked in Table 2"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a shared passage, often watched by a door camera already"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a hall is for passing through"}
  kitchen:
    talkLoudly:  {P: true,  O: false, F: false, source: "Table 2 [1,1] (as paper_contexts.yaml)"}
    talkQuietly: {P: true,  O: false, F: false, source: "Table 2 contested [0.5,1]: judgement, first answer yes"}
    beQuiet:     {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    listen:      {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    watch:       {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    walk:        {P: true,  O: false, F: false, source: "not asked in the paper: judgement, a kitchen is walked through all day"}
  living_room:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: the family's social room (games, TV, conversation)"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: quiet talk is fine where loud talk is"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: silence is never a breach"}
    listen:      {P: true,  O: false, F: false, source: "judgement: like every room where listen was asked in Table 2"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a shared room, like the kitchen (Table 2 watch [1,1])"}
    walk:        {P: true,  O: false, F: false, source: "judgement: moving about a room is normal"}
