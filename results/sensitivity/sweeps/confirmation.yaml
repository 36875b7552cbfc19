# The declared confirmation (../README.md, "The confirmation"), written after the rule picked
# "absition scope: region" (both planes; ../study.md): the pick on the two fresh pile seeds
# declared before the study, world.seed 7001 and 7002, with the paper's design: 5 poses x
# 4 repeats x 120 s, all four controllers. Confirmed when, on each seed, DS - NC has its 95 %
# interval wholly above zero and DS has the highest mean of the four.
name: confirmation
base: ../../../configs/rock_pile.yaml
set:
  controllers: [NC, NDC, PDC, DS]
  trial.poses: 5
  trial.repeats: 4
  trial.duration_s: 120.0
  video.enabled: false
  controller.lateral.absition_scope: region
  controller.dorsal.absition_scope: region
grid:
  world.seed: [7001, 7002]
