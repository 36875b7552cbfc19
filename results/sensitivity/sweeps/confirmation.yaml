# The declared confirmation (../README.md, "The confirmation"). At record version 3 the rule picks
# nothing (../study.md: no eligible point has DS - NC wholly above zero), so, as declared (rule,
# step 4), it runs today's defaults on the two fresh pile seeds declared before the study,
# world.seed 7001 and 7002, with the paper's design: 5 poses x 4 repeats x 120 s, all four
# controllers. (At record version 2 the rule picked "absition scope: region" and this file set
# controller.lateral.absition_scope and controller.dorsal.absition_scope to region; that run's
# folder is the record kept until this one replaces it.) Written, with confirmation_region.yaml,
# before any trial of either ran at record version 3.
name: confirmation
base: ../../../configs/rock_pile.yaml
set:
  controllers: [NC, NDC, PDC, DS]
  trial.poses: 5
  trial.repeats: 4
  trial.duration_s: 120.0
  video.enabled: false
grid:
  world.seed: [7001, 7002]
