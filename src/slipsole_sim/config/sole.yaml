# SlipSole default sole: the thesis prototype (ch. 3 Combined Models), SI units.
# GENERATED from the dataclass defaults in slipsole_sim/params.py (which documents every
# field and its source): regenerate with `python -m slipsole_sim.params --write-config`.
# A ROS 2 params file: pass it to any node with --ros-args --params-file <this file>;
# the simulation core loads the same file (slipsole_sim.params.load_sole_params).
/**:
  ros__parameters:
    sole:
      masses:
        m1: 70.0
        m2: 0.5
        single_mass: false
      geometry:
        sole_length: 0.25
        sole_width: 0.08
        n_bladders: 4
        bladder_height: 0.04
        wall_thickness: 0.0025
        n_inner_walls: 3
        wall_width: 0.08
        min_gap: 0.0005
      walls:
        model: post_buckled
        youngs_modulus: 3000000.0
        collapse_fraction: 0.9
        solid_length_fraction: 0.1
        transition_half_width: 0.0008
        damping_ratio: 0.9
        linear_stiffness: 2000.0
        attached: true
        damping_onset: 0.001
      air:
        enabled: true
        temperature: 293.15
        atmospheric_pressure: 101325.0
        kinematic_viscosity: 1.568e-05
        density: 1.204
        molar_mass: 0.0289647
      valves:
        law: lohm
        lohms: 678.8
        units_constant: 6.550871154148127e-07
        temperature_factor: 1.0
        valves_per_bladder: 4
        flow_multiplier: 1.0
        response_delay: 0.004
        opening_time: 0.002
        tube_length: 0.03
        tube_diameter: 0.0016
        tube_roughness: 1.5e-06
        minor_loss_coefficient: 0.0
        haaland_iterations: 4
        sonic_conductance: 3.0e-09
        critical_pressure_ratio: 0.4
      refill:
        model: check_valve
        sonic_conductance: 2.0e-09
        critical_pressure_ratio: 0.45
        cracking_pressure: 300.0
        pump_pressure: 101325.0
      ground_contact:
        model: flores
        stiffness: 20000000.0
        exponent: 1.5
        restitution: 0.842
        damping: 0.0
        engage_gap: -1.0
        min_approach_speed: 0.1
      inner_contact:
        model: flores
        stiffness: 20000000.0
        exponent: 1.5
        restitution: 0.842
        damping: 0.0
        engage_gap: -1.0
        min_approach_speed: 0.1
      ground_friction:
        law: coulomb
        mu_s: 0.3
        mu_k: 0.25
        epsilon: 0.0001
        stribeck_velocity: 0.01
        stribeck_exponent: 2.0
        viscous: 0.0
        lugre_sigma0: 10000.0
        lugre_sigma1: 100.0
        lugre_sigma2: 0.0
        impact_cof_rise: 0.0
        impact_cof_ref: 1000.0
        impact_cof_scale: 500.0
      floor:
        contaminant: dry
        surface: vinyl
        footwear: treaded
        boundary_reference_pressure: 200000.0
        pressure_exponent: 0.0
        flow_factor: true
        channel_depth: 0.5
      inner_friction:
        law: coulomb
        mu_s: 1.0
        mu_k: 0.8
        epsilon: 0.0001
        stribeck_velocity: 0.01
        stribeck_exponent: 2.0
        viscous: 0.0
        lugre_sigma0: 10000.0
        lugre_sigma1: 100.0
        lugre_sigma2: 0.0
        impact_cof_rise: 0.0
        impact_cof_ref: 1000.0
        impact_cof_scale: 500.0
      environment:
        gravity: 9.80665
        slope_deg: 0.0
      integrator:
        dt: 0.0002
        record_interval: 0.0004
      outer_wall_stiffness:
        enabled: false
        stiffness: 0.0
      initial_buckling:
        enabled: false
        peak_force: 0.0
        peak_compression: 0.003
      rubber_shear:
        enabled: false
        coefficient: 0.0
        time_constant: 0.3
      air_film:
        enabled: false
        stiffness: 0.0
        time_constant: 0.02
      rig_compliance:
        enabled: false
        mass: 20.0
        frequency: 20.0
        damping_ratio: 0.1
