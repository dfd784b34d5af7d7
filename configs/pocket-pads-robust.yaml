# configs/pocket-pads.yaml with the inputs as a shop floor knows them (the uncertainty section at
# the end, docs/robustness.md): the answer is the smallest clamp forces that hold at every sampled
# position for every input of the set, set at F and delivered at F (1 - clamp_force_accuracy).
# The pocket example of the paper ("Mathematical methodology for optimization of the clamping
# forces accounting for workpiece vibratory behaviour") held by a fixture as built in practice:
# flat rest pads on the six locators and four hydraulic clamps with flat pads, the paper's two
# side clamps plus two pressing down on the top face outside the pocket. Block, pocket, cut and
# everything below the fixture are those of configs/pocket.yaml (docs/model.md Section 10).
# Coordinates are in the workpiece frame: origin at the centre of mass of the uncut block,
# z up, gravity along -z. Values marked (*) are not in the paper; docs/model.md Section 10 says
# where they come from.
name: pocket-pads-robust
description: robust certificate over a shop-floor uncertainty set; Al 7075 block, 3-2-1 flat rest pads and four flat-pad clamps (two on the top face), 30 x 16 pocketing passes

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
    rest_pad:                        # (*) flat rest pad, face diameter 20 mm (a common catalogue size of
      law: flat-pad                  # flat-faced rest buttons and clamp contact bolts, which run ~10-40 mm);
      pad_radius_mm: 10              # body as the paper's element (r 20 mm, L 30 mm, Section 3)
      body_radius_mm: 20
      length_mm: 30
    clamp_pad:                       # (*) flat contact bolt of the clamps, face diameter 20 mm, same body
      law: flat-pad
      pad_radius_mm: 10
      body_radius_mm: 20
      length_mm: 30
  friction_coefficient: 0.35         # static, Table 3
  contact_yield: report              # P_y = S_y pi a^2 = 157 kN for these pads (docs/model.md Section 2)
  min_locator_force_n: 0             # P_min of the restraint check (docs/model.md Section 7)
  # (*) Actuators, not from the paper: hydraulic clamps (F = p A) on a common workholding supply
  # of 50-350 bar (350 bar = 5000 psi, the standard rating of industrial workholding hydraulics;
  # below ~50 bar a pressure-reduced circuit no longer holds its setting reliably).
  #   C1, C2 side clamps: block cylinders, piston 25 mm (A = 490.9 mm^2): 50-350 bar -> 2455-17181 N
  #   C3, C4 swing clamps on the top face, piston 25 mm, arm ratio 0.6 (clamping force = 0.6 p A,
  #   so the effective area is 294.5 mm^2): 50-350 bar -> 1473-10308 N
  # Each clamp's min_force_n / max_force_n replace the optimiser's common bounds for it;
  # piston_area_mm2 makes the results give the supply pressure (bar) per clamp.
  clamp_forces_n: [6830, 4330, 2000, 2000]   # nominal: the paper's first-pass side forces, 2 kN on the top
  # Normals are derived from the face when omitted. workpiece_stiffness_n_per_m is the
  # workpiece local stiffness k_w (x_i, y_i, z_i), in series (*: the value calibrated for
  # pocket.yaml, docs/model.md Section 10, kept for the pads).
  contacts:                          # locator positions: Table 2
    - {name: L1, kind: locator, position_mm: [-100, -100, -150], element: rest_pad, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L2, kind: locator, position_mm: [-100,  100, -150], element: rest_pad, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L3, kind: locator, position_mm: [ 100,    0, -150], element: rest_pad, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L4, kind: locator, position_mm: [-100, -150,  -50], element: rest_pad, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L5, kind: locator, position_mm: [ 100, -150,  -50], element: rest_pad, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L6, kind: locator, position_mm: [-150,    0,  -50], element: rest_pad, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: C1, kind: clamp,   position_mm: [   0,  150,  -50], element: clamp_pad, workpiece_stiffness_n_per_m: 5.9e7,
       min_force_n: 2455, max_force_n: 17181, piston_area_mm2: 490.9}
    - {name: C2, kind: clamp,   position_mm: [ 150,    0,  -50], element: clamp_pad, workpiece_stiffness_n_per_m: 5.9e7,
       min_force_n: 2455, max_force_n: 17181, piston_area_mm2: 490.9}
    # (*) top clamps pressing toward the base locators, on the top face outside the pocket
    # (pocket x, y in [-100, 100] mm; 25 mm of rim left either side of the clamp's pad)
    - {name: C3, kind: clamp,   position_mm: [-125,    0,  150], element: clamp_pad, workpiece_stiffness_n_per_m: 5.9e7,
       min_force_n: 1473, max_force_n: 10308, piston_area_mm2: 294.5}
    - {name: C4, kind: clamp,   position_mm: [ 125,    0,  150], element: clamp_pad, workpiece_stiffness_n_per_m: 5.9e7,
       min_force_n: 1473, max_force_n: 10308, piston_area_mm2: 294.5}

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

spindle:                             # (*) per axis: 1200 Hz, 5e7 N/m, zeta 0.05
  x: {natural_frequency_hz: 1200, stiffness_n_per_m: 5.0e7, damping_ratio: 0.05}
  y: {natural_frequency_hz: 1200, stiffness_n_per_m: 5.0e7, damping_ratio: 0.05}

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
  upper_bound_ceiling_n: 17200       # (*) the side clamps' actuator maximum (350 bar on 4.91 cm^2)
  grid_tolerance_n: 1.0
  seed: 0

analysis:
  criterion: nonlinear               # certified: the nonlinear contact check holds at every sampled position;
                                     # liftoff-restraint (alias default): lift-off (23a) + restraint;
                                     # paper: lift-off (23a) + local slip (23b) (docs/model.md Section 7)
  sample_spacing_mm: 10              # tool positions along a pass, start and end included
  steps_per_tooth: 64                # time-domain step T / N_s
  harmonics: 32                      # tooth-frequency harmonics of the steady-state response
  friction_facets: 8                 # inscribed friction polygon of the restraint check (a warm-started LP
                                     # per instant above two clamps, checks/restraint.py)
  modes: 6
  flexible:
    element_size_mm: 25
    patch_half_size_mm: 10
    modes: 12

# uncertain inputs (the same set as configs/uncertainty/shop-floor.yaml)
uncertainty:
  friction_coefficient: [0.28, 0.42]  # steel on Al 7075, dry: 0.35 +- 20 %
  cutting_coefficients: 0.15          # coefficients from a survey, not calibrated on this tool
  spindle_frequency: 0.03             # a tap-tested mode; it shifts with speed and temperature
  spindle_stiffness: 0.10
  spindle_damping_ratio: 0.30         # damping is the least repeatable modal figure
  contact_stiffness: 0.20             # Hertz/Mindlin contact stiffness of real, rough surfaces
  fixture_damping_ratio: 0.30
  clamp_force_accuracy: 0.05          # hydraulic clamps: supply pressure regulation
  density: 0.01                       # a certified plate
