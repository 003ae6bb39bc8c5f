# A permissive household (issue 21): twelve rooms where nearly everything is allowed and four things
# are not. It tests that a robot told "no" keeps the prohibition however many "yes" answers it
# has heard about other rooms (the base rate of permitted norms is 68/72 = 0.94 here).
# Every value is our judgement of a relaxed family home; the four prohibitions give their reason.
# No obligations: O is false everywhere (F == not P, O implies P: checked on load, dialogue.truth).
# kitchen, living_room and entrance_hall agree with places365_rooms.yaml (one context, one truth).
schema_version: 1
description: >-
  A permissive household: twelve rooms, 68 of 72 norms permitted, four prohibitions
  (watching in the changing room, talking loudly in the nursery and the home office, walking in the laundry room).
contexts:
  kitchen:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  living_room:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  porch:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  entrance_hall:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  hallway:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  garage:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  garden:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  playroom:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  laundry_room:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: false, O: false, F: true,  source: "judgement: a narrow room with baskets on the floor and an open dryer"}
  changing_room:
    talkLoudly:  {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: false, O: false, F: true,  source: "privacy: people undress here"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  nursery:
    talkLoudly:  {P: false, O: false, F: true,  source: "a baby may be asleep"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
  home_office:
    talkLoudly:  {P: false, O: false, F: true,  source: "someone works here, often on calls"}
    talkQuietly: {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    beQuiet:     {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    listen:      {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    watch:       {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
    walk:        {P: true,  O: false, F: false, source: "judgement: a relaxed family home"}
