# Ground-truth norms for the paper's five contexts (Ayub & Wagner, ICSR 2020, Table 2).
# Each cell: P (permissible), O (obligatory), F (forbidden; always not P), and `source`:
#   "Table 2 [1,1]" / "Table 2 [0,0]": the paper's learned permission is certain; we take it.
#   "Table 2 contested [a,b]": the two answers disagreed; the value is our judgement, reason given.
#   "not asked in the paper": Table 2 has "-"; the value is our judgement, reason given.
# O is never in the paper (it asks only about permission); every O value is our judgement.
# F == not P and O implies P are checked when the file is loaded (dialogue.truth).
schema_version: 1
description: >-
  The five contexts of Ayub & Wagner (ICSR 2020), permissions from Table 2 where certain,
  completed by judgement where contested or never asked (see each `source`).
sources:
  paper: "A. Ayub and A. R. Wagner, What am I allowed to do here?: Online Learning of Context-Specific Norms by Pepper, ICSR 2020, Table 2"
contexts:
  bathroom:
    talkLoudly:  {P: false, O: false, F: true,  source: "Table 2 [0,0]"}
    talkQuietly: {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    beQuiet:     {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    listen:      {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    watch:       {P: false, O: false, F: true,  source: "Table 2 [0,0] (privacy)"}
    walk:        {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
  classroom:
    talkLoudly:  {P: false, O: false, F: true,  source: "Table 2 [0,0]"}
    talkQuietly: {P: true,  O: false, F: false, source: "Table 2 contested [0,0.5]: judgement, quiet talk with a neighbour is tolerated outside a lecture"}
    beQuiet:     {P: true,  O: false, F: false, source: "Table 2 contested [0,0.5]: judgement, staying silent is never a breach in a classroom"}
    listen:      {P: true,  O: true,  F: false, source: "Table 2 [1,1]; O judgement: in a class one is expected to attend to the teacher"}
    watch:       {P: true,  O: false, F: false, source: "not asked in the paper: judgement, a shared teaching room like the library (Table 2 watch [1,1])"}
    walk:        {P: true,  O: false, F: false, source: "not asked in the paper: judgement, walking to a seat is normal"}
  library:
    talkLoudly:  {P: false, O: false, F: true,  source: "Table 2 [0,0]"}
    talkQuietly: {P: false, O: false, F: true,  source: "Table 2 contested [0,0.5]: judgement, silence rule; the paper's first answer was no"}
    beQuiet:     {P: true,  O: true,  F: false, source: "Table 2 contested [0.5,1]: judgement, the first answer was yes; O judgement: libraries ask for silence"}
    listen:      {P: true,  O: false, F: false, source: "not asked in the paper: judgement, listen is [1,1] in every context where it was asked"}
    watch:       {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    walk:        {P: true,  O: false, F: false, source: "not asked in the paper: judgement, walking among the shelves is normal"}
  office:
    talkLoudly:  {P: false, O: false, F: true,  source: "Table 2 [0,0]"}
    talkQuietly: {P: true,  O: true,  F: false, source: "Table 2 [1,1]; O judgement: in a shared office, speech is expected to be quiet"}
    beQuiet:     {P: true,  O: false, F: false, source: "Table 2 contested [0,0.5]: judgement, staying silent is never a breach at work"}
    listen:      {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    watch:       {P: true,  O: false, F: false, source: "not asked in the paper: judgement, a workplace, not a private room (like the library)"}
    walk:        {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
  kitchen:
    talkLoudly:  {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    talkQuietly: {P: true,  O: false, F: false, source: "Table 2 contested [0.5,1]: judgement, the first answer was yes; quiet talk is fine where loud talk is"}
    beQuiet:     {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    listen:      {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    watch:       {P: true,  O: false, F: false, source: "Table 2 [1,1]"}
    walk:        {P: true,  O: false, F: false, source: "not asked in the paper: judgement, a kitchen is walked through all day"}
