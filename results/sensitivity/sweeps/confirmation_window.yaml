# An exploratory follow-up to the confirmation, not part of the declaration (written after the
# confirmation had run): DS with today's readings (absition scope: window) on the same two fresh
# piles and the same 5 poses x 4 repeats x 120 s. NC, PDC and NDC never read the absition, so
# their trials are the confirmation's own to the bit; only DS is run here, and collect.py pairs
# it with the confirmation's NC trials on (world seed, pose, repeat).
name: confirmation_window
base: ../../../configs/rock_pile.yaml
set:
  controllers: [DS]
  trial.poses: 5
  trial.repeats: 4
  trial.duration_s: 120.0
  video.enabled: false
grid:
  world.seed: [7001, 7002]
