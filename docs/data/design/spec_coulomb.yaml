# The same slips with plain Coulomb floor friction (no impact COF rise), docs/design.md:
#   campaign design --out out/campaigns/design_coulomb --spec docs/data/design/spec_coulomb.yaml --chunk 2
n_slips: 20
flow_multipliers: [20, 100]
latencies_s: [0.005, 0.02]
masses_kg: [70]
bladder_heights_m: [0.04]
impact_cof_rise: 0.0
