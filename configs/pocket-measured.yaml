# The paper's pocket with the spindle-tool modes fitted to measured tap tests (configs/measured/,
# synthetic measurements of known modes: docs/measured.md) instead of typed ones.
# The pocket example of the paper ("Mathematical methodology for optimization of the clamping
# forces accounting for workpiece vibratory behaviour"), as written out in docs/model.md Section 10.
# Coordinates are in the workpiece frame: origin at the centre of mass of the uncut block,
# z up, gravity along -z. Values marked (*) are not in the paper; docs/model.md Section 10 says
# where they come from.
name: pocket-measured
description: Al 7075 block, 3-2-1 locators and two clamps, 30 x 16 pocketing passes

workpiece:
  model: rigid                       # rigid (default) | flexible (hexahedral FE mesh)
  block:                             # 300 x 300 x 300 mm (*), faces at x, y = +-150, base z = -150 (Table 2)
    lower_mm: [-150, -150, -150]
    upper_mm: [150, 150, 150]
  material:                          # Table 3
    name: Aluminium 7075-T6
    density_kg_per_m3: 2700
    youngs_modulus_gpa: 70.3
    poisson_ratio: 0.354
    yield_strength_mpa: 500

fixture:
  material:                          # Table 3
    name: Steel 1018
    youngs_modulus_gpa: 201
    poisson_ratio: 0.296
  elements:
    standard:                        # all elements identical: cylinder r 20 mm, L 30 mm, tip R 19.8 mm (Section 3)
      body_radius_mm: 20
      length_mm: 30
      tip_radius_mm: 19.8
  friction_coefficient: 0.35         # static, Table 3
  contact_yield: report              # enforce | report: eq. (21) is reported (the paper's forces violate it, docs/model.md Section 2)
  min_locator_force_n: 0             # P_min of the restraint check (docs/model.md Section 7)
  clamp_forces_n: [6830, 4330]       # nominal: the paper's first-pass optimum
  # Normals are derived from the face when omitted. workpiece_stiffness_n_per_m is the
  # workpiece local stiffness k_w (x_i, y_i, z_i), in series (*: calibrated, docs/model.md Section 10).
  contacts:                          # Table 2
    - {name: L1, kind: locator, position_mm: [-100, -100, -150], element: standard, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L2, kind: locator, position_mm: [-100,  100, -150], element: standard, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L3, kind: locator, position_mm: [ 100,    0, -150], element: standard, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L4, kind: locator, position_mm: [-100, -150,  -50], element: standard, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L5, kind: locator, position_mm: [ 100, -150,  -50], element: standard, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L6, kind: locator, position_mm: [-150,    0,  -50], element: standard, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: C1, kind: clamp,   position_mm: [   0,  150,  -50], element: standard, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: C2, kind: clamp,   position_mm: [ 150,    0,  -50], element: standard, workpiece_stiffness_n_per_m: 5.9e7}

gravity: true                        # the paper leaves gravity out; without it the base locators carry nothing (docs/model.md Section 3)

tool:                                # Table 1
  diameter_mm: 25.4
  flutes: 4
  helix_angle_deg: 30
  helix_model: false                 # the paper neglects the helix (F_z = 0)

cutting:                             # Table 1: feed per tooth 0.6 mm, tooth frequency 166.7 Hz
  spindle_speed_rpm: 2500
  feed_rate_mm_per_s: 100
  axial_depth_mm: 5
  radial_depth_mm: 12.5
  milling: down

cutting_coefficients:                # (*) Al 7075-T6, carbide, dry: published milling-coefficient survey
  source: published milling-coefficient survey (docs/model.md Section 10)
  tangential_cutting_n_per_mm2: 767
  radial_cutting_n_per_mm2: 168.8
  axial_cutting_n_per_mm2: 222
  tangential_edge_n_per_mm: 27.7
  radial_edge_n_per_mm: 26.6
  axial_edge_n_per_mm: 0.7

tool_path:                           # (*) 30 levels x 16 passes along +x; 22.2 % of the volume removed
  pocket:
    lower_mm: [-100, -100, 0]
    upper_mm: [100, 100, 150]
  depth_per_level_mm: 5
  radial_step_mm: 12.5
  pass_direction: +x
  stripe_direction: -y               # stripes from +y to -y: uncut material on the -y side, down milling

spindle:                             # measured tap tests, fitted when loaded (docs/measured.md): what
  x: {frf_file: measured/tool-x.uff, band_hz: [200, 5000]}    # `clampopt fit-frf ... --band 200-5000` prints
  y: {frf_file: measured/tool-y.frf, band_hz: [200, 5000]}

fixture_damping:                     # (*) zeta = 0.05 at 206 Hz and 414 Hz
  rayleigh_alpha_per_s: 86.4
  rayleigh_beta_s: 2.57e-5

optimizer:                           # Table 5 (the paper's PSO: --method pso)
  method: rays                       # deterministic ray search: the paper's PSO optimum in 1/6 of the evaluations
  particles: 30
  max_iterations: 50
  inertia_weight_start: 0.9
  inertia_weight_end: 0.4
  c1: 1.0
  c2: 1.0
  stall_iterations: 8
  tolerance: 1.0e-3
  lower_bound_n: 1000
  upper_bound_n: 8000                # "can be updated during search": grown by bound_growth_factor
  bound_growth_factor: 1.5
  upper_bound_ceiling_n: 64000
  grid_tolerance_n: 1.0
  seed: 0

analysis:
  criterion: nonlinear               # certified: the nonlinear contact check holds at every sampled position;
                                     # liftoff-restraint (alias default): lift-off (23a) + restraint;
                                     # paper: lift-off (23a) + local slip (23b) (docs/model.md Section 7)
  sample_spacing_mm: 10              # tool positions along a pass, start and end included
  steps_per_tooth: 64                # time-domain step T / N_s
  harmonics: 32                      # tooth-frequency harmonics of the steady-state response
  modes: 6
  flexible:
    element_size_mm: 25
    patch_half_size_mm: 10
    modes: 12
