# The demo's former scenario, as this bag was recorded (before the physical floor of
# docs/friction.md): a heel-strike slip on a contaminated floor.
#
# One stance of the gait scenario (docs/gait.md, every gait field at its default), step 0 of
# seed 0: the walker (70 kg) steps onto a floor with mu_s ~0.1 and mu_k ~0.07; the heel
# keeps sliding from touchdown and, left alone, passes 0.5 m/s (a dangerous slip).
#
# The sole differs from the thesis prototype (config/sole.yaml) in two documented ways:
# - valves with 10x the prototype's flow (Fig. 3.19): the prototype's 400 ms deflation is
#   far too slow to act within the ~100-200 ms in which a slip becomes dangerous;
# - an impact COF rise of 0.1 above 1000 N (scale 500 N): an illustrative size, measured by
#   no one (the thesis' Fig. 4.15-4.16 show a COF change on a dry rig but print no size).
#   With constant Coulomb friction the collapse only redistributes the normal force in time
#   and cannot shorten the slip; with the rise it does. On the physical floors of
#   docs/friction.md the benefit mostly vanishes (docs/plant.md, "What the impact does to a
#   slip"); the shipped demo no longer uses the rise.
scenario:
  name: heel_slip_prototype_valves
  description: heel-strike slip on a contaminated floor, 70 kg walker, 10x valves
  type: gait
  seed: 0
  sole:
    valves: {flow_multiplier: 1.0}
    ground_friction: {impact_cof_rise: 0.1, impact_cof_ref: 1000.0, impact_cof_scale: 500.0}
  gait:
    step: 0
    floor: contaminated
