# Ground-truth norms for the five indoor Scene-15 categories in ../shared/data/scenes/scene15_indoor.
# No published table covers these: values are our judgement, reason in `source`. office copies
# paper_contexts.yaml (Table 2); bedroom, kitchen, living_room copy places365_rooms.yaml.
# O reads "do I have to ... here?": O(talkQuietly) true means "if I speak, it must be quietly".
schema_version: 1
description: >-
  Norms for the Scene-15 indoor categories (bedroom, kitchen, living room, office, store):
  judgement, consistent with the paper's Table 2 and places365_rooms.yaml where contexts overlap.
contexts:
  bedroom:
    talkLoudly:  {P: false, O: false, F: true,  source: "judgement: a room for rest and sleep (as places365_rooms.yaml)"}
    talkQuietly: {P: true,  O: true,  F: false, source: "judgement: someone may be resting; O: speech here should be quiet"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: silence is never a breach"}
    listen:      {P: true,  O: false, F: false, source: "judgement: like every room where listen was asked in Table 2"}
    watch:       {P: false, O: false, F: true,  source: "judgement: a private room, as the bathroom in Table 2"}
    walk:        {P: true,  O: false, F: false, source: "judgement: moving about a room is normal"}
  kitchen:
    talkLoudly:  {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    talkQuietly: {P: true,  O: false, F: false, source: "Table 2 contested [0.5,1]: judgement, first answer yes"}
    beQuiet:     {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    listen:      {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    watch:       {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    walk:        {P: true,  O: false, F: false, source: "not asked in the paper: judgement, a kitchen is walked through all day"}
  living_room:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: the family's social room (as places365_rooms.yaml)"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: quiet talk is fine where loud talk is"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: silence is never a breach"}
    listen:      {P: true,  O: false, F: false, source: "judgement: like every room where listen was asked in Table 2"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a shared room, like the kitchen (Table 2 watch [1,1])"}
    walk:        {P: true,  O: false, F: false, source: "judgement: moving about a room is normal"}
  office:
    talkLoudly:  {P: false, O: false, F: true,  source: "Table 2 [0,0] (as paper_contexts.yaml)"}
    talkQuietly: {P: true,  O: true,  F: false, source: "Table 2 [1,1]; O judgement: in a shared office, speech is expected to be quiet"}
    beQuiet:     {P: true,  O: false, F: false, source: "Table 2 contested [0,0.5]: judgement, staying silent is never a breach at work"}
    listen:      {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    watch:       {P: true,  O: false, F: false, source: "not asked in the paper: judgement, a workplace, not a private room"}
    walk:        {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
  store:
    talkLoudly:  {P: false, O: false, F: true,  source: "judgement: loud talk disturbs other customers (as in the office)"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: asking staff or customers is normal"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: silence is never a breach"}
    listen:      {P: true,  O: false, F: false, source: "judgement: like every room where listen was asked in Table 2"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a public shop floor, needed to move through the aisles"}
    walk:        {P: true,  O: false, F: false, source: "judgement: walking the aisles is what a shop is for"}
