# Walking: one gait step per pass; the sole_plant node in `loop` walks step after step (each
# pass the next gait step: a new draw of every gait parameter), floors from its walk_floors
# schedule (docs/graph.md, "Walking in real time"). The gait is the gait_contaminated.yaml
# one (all defaults, docs/gait.md) on a dry floor unless the schedule says otherwise.
#
# The detector's streams (imu, wall_strain, ground_wrench) stay at 1 kHz; the bladder
# pressures, which only the tools and the live view read, go out at 100 Hz (two soles at
# 1 kHz x 8 streams do not fit this 2-core machine next to the rest of the graph).
scenario:
  name: walk
  description: walking, one gait step per pass (sole_plant loop, walk_floors)
  type: gait
  seed: 0
  gait:
    step: 0
    floor: dry
  sensors:
    pressure:
      rate: 100.0
