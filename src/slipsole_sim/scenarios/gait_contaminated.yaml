# Gait scenario: normal walking onto a contaminated floor (unexpected slips).
#
# Read with slipsole_sim.gait.load_gait_scenario(path) -> {'gait': GaitParams, 'batch': {...}}.
# Every field is optional (the defaults are the values below). Units are SI: s, m, kg, m/s,
# rad; GRF values are in body weights (BW = body mass x g) and profile times are fractions
# of the stance duration (0 = heel strike, 1 = toe-off).
#
# A "range" field takes either a number (fixed) or [low, high]; each step draws a value
# uniformly from [low, high] with its own seeded generator. Unknown fields and impossible
# values (negative mass, stance <= 0, mu_k above mu_s, profile knots out of order ...) are
# refused with an error naming the field, e.g. "gait.contaminated_floor.mu_k: ...".

# As a scenario file (type gait) it is one step: `simulate` runs step `step` of the batch;
# batch tools (make bench, the detector evaluation) draw steps 0..n-1 from the same seed.
scenario:
  name: gait_contaminated
  description: a heel-strike step onto a contaminated floor (an unexpected slip)
  type: gait
  seed: 0                            # root seed; step i draws from SeedSequence(seed, spawn_key=(i,))
  gait:
    step: 0                          # which step of the batch this file runs
    body_mass: 70.0                   # kg, walker's mass (thesis Fig. 3.10: 70 kg)
    effective_mass_share: [0.20, 0.30]  # M1 / body mass: inertia the slipping sole drags along
                                      #   (leg + part of the trunk); calibrated to slip kinematics
    stance_time: [0.60, 0.70]         # s, stance duration at normal walking speed (Perry 1992)
    duty_factor: [0.60, 0.62]         # stance / stride time; only sets meta['stride_time']

    vertical:                         # vertical GRF, approximate shape after Winter (2009)
      transient_peak: [0.35, 0.55]    # BW, heel-strike transient (Whittle 1999)
      transient_time: [0.025, 0.035]  # stance fraction of the transient (~16-25 ms)
      transient_dip: 0.92             # shoulder after the transient (at 1.7 x its time), x peak
      first_peak: [1.10, 1.20]        # BW, weight-acceptance peak
      first_peak_time: [0.20, 0.25]   # stance fraction
      valley: [0.70, 0.80]            # BW, mid-stance valley
      valley_time: [0.45, 0.52]       # stance fraction
      second_peak: [1.05, 1.15]       # BW, push-off peak
      second_peak_time: [0.75, 0.80]  # stance fraction

    shear:                            # AP shear demand as a required-COF curve (F_x / F_z)
      rcof_peak: [0.17, 0.25]         # braking RCOF peak (Redfern et al. 2001; Chang et al. 2011)
      rcof_peak_time: [0.08, 0.14]    # stance fraction of that peak (~50-90 ms after heel strike)
      braking_end: [0.48, 0.55]       # stance fraction where braking turns into propulsion
      propulsion_rcof_peak: [0.18, 0.24]  # |RCOF| at the propulsive peak
      propulsion_peak_time: [0.82, 0.88]  # stance fraction of the propulsive peak

    heel:                             # heel strike
      horizontal_velocity: [0.2, 1.0] # m/s forward, heel velocity at contact (Lockhart et al. 2003)
      vertical_velocity: [0.1, 0.5]   # m/s downward at contact; annotation only (meta)
      foot_mass_share: 0.061          # foot + shank / body mass (Winter 2009); the sole lands with
                                      #   horizontal_velocity x foot mass / (M1 + M2). Set it equal to
                                      #   effective_mass_share to land with the full heel velocity

    pitch:                            # foot pitch table theta(t) for an IMU model (+ = toes up)
      heel_strike: [0.2618, 0.4363]   # rad, 15-25 deg at heel strike (Mariani et al. 2010)
      foot_flat_time: [0.12, 0.18]    # stance fraction where theta reaches 0 (foot flat, ~15 %)
      heel_off_time: [0.55, 0.65]     # stance fraction where the heel rises again
      toe_off: [-1.1345, -0.9599]     # rad, -65 to -55 deg at toe-off
    foot:                             # the rockers, the IMU and the CoP on the sole (foot.py)
      rolling: true                   # false: the IMU only pitches, on the contact point
      heel_pivot_x: [0.015, 0.030]    # m from the heel end: heel contact in the heel rocker
      forefoot_pivot_x: [0.170, 0.190]  # m: metatarsal heads, pivot of the forefoot rocker
      toe_off_cop_x: [0.200, 0.225]   # m: centre of pressure at toe off
      imu_x: 0.10                     # m: the IMU along the sole (midfoot)
      imu_z: 0.045                    # m: the IMU above the sole bottom (on the bladders)
      impact_duration: [0.010, 0.020] # s: heel-strike arrest of the foot's velocity

    floor: contaminated               # floor used by build_gait_setup: dry | contaminated
    dry_floor:                        # shoe-floor COF, dry (Chang et al. 2001: ~0.4-0.6)
      mu_s: [0.45, 0.60]              # static COF
      mu_k: [0.35, 0.45]              # kinetic COF; its high must not exceed mu_s low
    contaminated_floor:               # water / soap / oil on smooth flooring: ~0.05-0.15
      mu_s: [0.09, 0.15]              # static COF
      mu_k: [0.05, 0.09]              # kinetic COF; its high must not exceed mu_s low

    truth:                            # slip ground truth (slipsole_sim.gait.annotate_truth)
      contact_force: 20.0             # N, the sole is on the floor above this normal force
      settle_distance: 0.01           # m, a slide must go on this far after onset to count
      speed_growth: 0.02              # m/s, speed rise that makes a speed minimum a slip onset
      slip_distance: 0.03             # m, a slide longer than this is a slip (microslips < 3 cm)
      slip_speed: 0.2                 # m/s, an accelerating slide faster than this is a slip
      dangerous_speed: 0.5            # m/s, an accelerating slide faster than this is dangerous
                                      #   (Strandberg and Lanshammar 1981)
      dangerous_distance: 0.10        # m, a slide longer than this is dangerous (same source)
      window: 0.3                     # s, slip distance also reported this long after onset

    table_dt: 0.001                   # s, sampling of the force / pitch tables
    duration_fraction: 1.0            # simulate this fraction of the stance (0 < f <= 1)

  batch:                              # generate_steps(n, kind, seed, slip_fraction=...)
    n: 100                            # number of steps
    kind: slip                        # normal (dry_floor) | slip (contaminated_floor) | mixed
    seed: 0                           # root seed; step i uses SeedSequence(seed, spawn_key=(i,))
    slip_fraction: 0.5                # kind=mixed: probability of a contaminated-floor step
