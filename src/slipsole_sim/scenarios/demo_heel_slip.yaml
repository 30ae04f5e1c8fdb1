# The main job's scenario (make demo): a heel-strike slip on a contaminated floor.
#
# One stance of the gait scenario (docs/gait.md, every gait field at its default), step 0 of
# seed 0: the walker (70 kg) steps onto the floor and the heel keeps sliding from touchdown.
# The gait's `floor: contaminated` picks the step (its forces and the drawn mu_s ~0.1,
# mu_k ~0.07 of the former, film-free demo floor); the friction under the sole comes from the
# physical floor below instead (docs/friction.md).
#
# The floor (sole.floor, docs/friction.md): vegetable oil on vinyl under a treaded heel.
# - measured (published): the oil's viscosity (Diamante & Lan 2014: ten vegetable oils
#   0.030-0.040 Pa s at 38 C, taken to 20 C with their Arrhenius energies: 0.049-0.081 Pa s;
#   0.060 chosen within it); the oil's boundary COF range (contaminated floors ~0.05-0.15,
#   Chang et al. 2001, from memory; heel-slide mu_k 0.10-0.22, Gronqvist 1995); negligible
#   fluid pressure under treaded shoes (IJTC 2012; Beschorner et al. 2014), which calibrates
#   the outsole's drainage cell.
# - chosen: this floor for the demo (a common slip: a kitchen floor, an ordinary treaded
#   shoe); the boundary COF 0.10 / 0.08 within the ranges; the 0.5 mm layer (poured films
#   0.3-3.3 mm, Front Public Health 2022); vinyl's roughness (Rq 1.5 um from its Rz band);
#   the tread geometry (80 blocks of 5 x 5 mm).
# Measured with it (python -m slipsole_tools.film_answer, out/friction/answer.json): the
# armed sole does NOT shorten this slip; with 10x valves it is ~1 cm longer. The sole helps
# only with a viscous contaminant under a worn heel, and even there every slip stays
# dangerous (docs/plant.md, "What the impact does to a slip").
#
# The sole differs from the thesis prototype (config/sole.yaml) in one documented way:
# valves with 10x the prototype's flow (Fig. 3.19): the prototype's 400 ms deflation is far
# too slow to act within the ~100-200 ms in which a slip becomes dangerous. No impact COF
# rise (impact_cof_rise 0, the default): the thesis prints no size for one; it stays in the
# calibration catalogue for a lab to measure.
scenario:
  name: demo_heel_slip
  description: heel-strike slip on vegetable oil (vinyl, treaded heel), 70 kg walker, 10x valves
  type: gait
  seed: 0
  sole:
    valves: {flow_multiplier: 10.0}
    floor: {contaminant: vegetable_oil, surface: vinyl, footwear: treaded}
  gait:
    step: 0
    floor: contaminated
