# Sensitivity study, confound "a true heap", rock pile: today's pile (about one layer: it covers
# about half the ground, and the robot's links touch the ground between rocks) against a heap of
# twice the rocks per m^2 dropped over four layers of rock diameters, on a 6 x 6 m region (2057
# rocks). Whether the robot is on rocks is measured by ground_contact_frac (the fraction of its
# links touching the ground, averaged over the trial). NC against DS, PDC and NDC joining,
# 3 poses x 2 repeats x 60 s.
# Today's values (the baseline point) are in ../readings_pile/ and, with all four controllers, in
# ../rocks_pile/: trials are deterministic, so running that point again here would only repeat its records.
name: heap_pile
base: ../../../configs/rock_pile.yaml
set:
  trial.poses: 3
  trial.repeats: 2
  trial.duration_s: 60.0
  controllers: [NC, NDC, PDC, DS]
  video.enabled: false
zip:
  world.rocks: [2057]
  world.region_m: [[6.0, 6.0]]
  world.layers: [4.0]
