# The design campaign behind docs/design.md:
#   campaign design --out out/campaigns/design --spec docs/data/design/spec.yaml --chunk 2
n_slips: 20
flow_multipliers: [5, 10, 20, 50, 100]
latencies_s: [0.005, 0.01, 0.02, 0.04, 0.07]
masses_kg: [70]
bladder_heights_m: [0.04]
