# An exploratory follow-up to the confirmation, not part of the declaration: DS with the absition
# kept per body region (absition scope: region, both planes; the reading the rule picked at record
# version 2) on the confirmation's two fresh piles and the same 5 poses x 4 repeats x 120 s. NC,
# PDC and NDC never read the absition, so their trials are the confirmation's own to the bit; only
# DS is run here, and collect.py pairs it with the confirmation's NC and DS trials on (world seed,
# pose, repeat). Written before any trial of it or of the confirmation ran at record version 3.
name: confirmation_region
base: ../../../configs/rock_pile.yaml
set:
  controllers: [DS]
  trial.poses: 5
  trial.repeats: 4
  trial.duration_s: 120.0
  video.enabled: false
  controller.lateral.absition_scope: region
  controller.dorsal.absition_scope: region
grid:
  world.seed: [7001, 7002]
