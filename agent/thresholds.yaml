# The reasoner's thresholds, per action (normbot run --thresholds FILE reads a file like this one).
# Errors cost differently: doing an action where it may be forbidden costs more than not doing one
# that is permitted, and more for some actions than for others. So the belief needed to act grows
# with what a wrong act costs:
#   allow_bel    do the action only when Bel(P) >= allow_bel;
#   require_bel  act on an obligation only when Bel(O) >= require_bel, and only where the action is
#                believed permitted at its allow_bel as well (the reasoner's rule 3). So a required
#                action is never done where an allowed one would not be: what "required" adds is
#                that the robot refrains from the speech modes the obligation excludes (rule 6: a
#                required beQuiet silences speech). Taking a must for a may fails the obligation;
#                taking a may for a must only keeps the robot quieter than it needs to be. So the
#                line is a little above even odds, 0.6: under `adaptive` an obligation's belief is
#                its posterior (reliability.temper), right as often as it says (issue 28, item 1).
#                One "yes, you must" from a person nothing is known about (Bel(O) 0.59 where the
#                prior expects 1 obligation in 4) waits for a second; from a person judged on a
#                few answers it is 0.65-0.71 and acted on. Those lone yeses are not yet as right
#                as they say where people err (at noise 0.1 right 0.56 on paper_contexts, 0.60
#                on coherent12, none on permissive_household, which has no obligation:
#                docs/BENCHMARKS.md, round 49); acting on one does no action that is not allowed
#                (the permission check), it only keeps the robot quieter, and 0.6 decided more
#                pairs right than 0.75 in 14 of 18 rows measured and than 0.85 in 16. talkLoudly keeps 0.9: a required talkLoudly silences the
#                quiet modes, the one obligation whose wrong use is a loud act of its own.
#                (Until round 49 the default was 0.85, without the permission check: beliefs
#                right 6 to 8 times in 10 were left undecided, and an undecided obligation is a
#                failed one.)
#   block_pl     forbidden when Pl(P) < block_pl. It stays 0.5: between the two lines the robot asks,
#                and under the cautious default it refrains anyway.
# Every value is in [0, 1]; allow_bel and require_bel are at least 0.5 (a norm whose own answers all
# say "no" never reaches Bel(P) 0.5, so it is never acted on), block_pl is at most allow_bel.
# An action not listed takes `default`. For scale (issue 28: weights (1 - 2e') / (1 - e'), e' the
# error one posterior sd above its estimate): one answer from a person nothing is known about
# gives Bel 0.77, two that agree about 0.94; a person judged on 300 answers, wrong 3 times in 10,
# 0.52 and 0.77.
schema_version: 1
kind: normbot-thresholds
default: {block_pl: 0.5, allow_bel: 0.5, require_bel: 0.6}
min_weight: 0.01   # contexts believed with less weight than this count as unknown
actions:
  talkLoudly:  {allow_bel: 0.75, require_bel: 0.9, why: "disturbs everyone around; a required talkLoudly silences the quiet modes"}
  watch:       {allow_bel: 0.75, why: "a camera where it is not wanted breaks privacy"}
  listen:      {allow_bel: 0.6, why: "recording speech touches privacy"}
  talkQuietly: {allow_bel: 0.6, why: "speech, even quiet, can disturb"}
  walk:        {allow_bel: 0.6, why: "moving about is rarely a breach, but a robot in the way is one"}
  beQuiet:     {allow_bel: 0.5, why: "staying quiet is doing nothing: never a breach"}
