# A thin-walled frame (all values (*): a design for this example, not from the paper): an
# Al 7075-T6 plate 160 x 100 x 40 mm pocketed down to a 4 mm floor, leaving 4 mm side walls
# along x and 12 mm end walls, the shape of an aerospace rib or a housing half. It sits on three
# base rest buttons; two side locators and a side clamp act on the 4 mm walls, low, 8 mm above
# the floor (where a fixture designer puts them on a thin wall: next to the floor that
# stiffens it); an end locator and an end clamp act on the 12 mm end walls; two swing clamps
# press the end walls' top face down toward the base buttons. The decision on the rigid body
# and on the flexible (FE) workpiece differ: README, docs/model.md Section 4.5.
# Coordinates are in the workpiece frame: origin at the centre of mass of the uncut plate,
# z up, gravity along -z.
name: thin-wall
description: Al 7075 frame, 4 mm walls and floor, 3-2-1 locators and four clamps, 9 x 11 pocketing passes

workpiece:
  model: flexible                    # the FE workpiece decides (docs/model.md 4.5); rigid: the 6-DOF body
  block:                             # 160 x 100 x 40 mm
    lower_mm: [-80, -50, -20]
    upper_mm: [80, 50, 20]
  material:
    name: Aluminium 7075-T6
    density_kg_per_m3: 2810
    youngs_modulus_gpa: 71.7
    poisson_ratio: 0.33
    yield_strength_mpa: 503

fixture:
  material:
    name: Steel 1018
    youngs_modulus_gpa: 201
    poisson_ratio: 0.296
  elements:
    button:                          # flat rest button / clamp bolt, face diameter 8 mm (a 4 mm wall takes
      law: flat-pad                  # no wider face low on it), body r 8 mm, L 25 mm; a spherical tip
      pad_radius_mm: 4               # would yield the aluminium at ~90 N
      body_radius_mm: 8
      length_mm: 25
  friction_coefficient: 0.3
  contact_yield: report
  min_locator_force_n: 0
  clamp_forces_n: [800, 800, 600, 600]
  # workpiece_stiffness_n_per_m: the rigid model's series k_w, the pocket example's value (a
  # block's): what a user copying that example would give. The flexible model ignores it (the
  # mesh carries the workpiece's compliance).
  contacts:
    - {name: L1, kind: locator, position_mm: [-70, -35, -20], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L2, kind: locator, position_mm: [-70,  35, -20], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L3, kind: locator, position_mm: [ 70,   0, -20], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L4, kind: locator, position_mm: [-45, -50,  -8], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L5, kind: locator, position_mm: [ 45, -50,  -8], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: L6, kind: locator, position_mm: [-80,   0,  -8], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: C1, kind: clamp,   position_mm: [  0,  50,  -8], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: C2, kind: clamp,   position_mm: [ 80,   0,  -8], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: C3, kind: clamp,   position_mm: [-74,   0,  20], element: button, workpiece_stiffness_n_per_m: 5.9e7}
    - {name: C4, kind: clamp,   position_mm: [ 74,   0,  20], element: button, workpiece_stiffness_n_per_m: 5.9e7}

gravity: true

tool:                                # solid carbide end mill, 12 mm, 3 flutes
  diameter_mm: 12
  flutes: 3
  helix_angle_deg: 35
  helix_model: false

cutting:                             # 14 500 rpm, 0.05 mm per tooth: tooth frequency 725 Hz; the speed is
  spindle_speed_rpm: 14500           # the top of the spindle's stability lobe at 4 mm (a_lim 4.83 mm on
  feed_rate_mm_per_s: 36.25          # the first pass; 12 000 rpm chatters above 1.34 mm)
  axial_depth_mm: 4
  radial_depth_mm: 9
  milling: down

cutting_coefficients:                # Al 7075-T6, carbide, dry: the pocket example's (published survey)
  source: published milling-coefficient survey (docs/model.md Section 10)
  tangential_cutting_n_per_mm2: 767
  radial_cutting_n_per_mm2: 168.8
  axial_cutting_n_per_mm2: 222
  tangential_edge_n_per_mm: 27.7
  radial_edge_n_per_mm: 26.6
  axial_edge_n_per_mm: 0.7

tool_path:                           # 9 levels of 4 mm x 11 stripes of 9 mm along +x
  pocket:                            # 4 mm side walls (y), 12 mm end walls (x), 4 mm floor
    lower_mm: [-68, -46, -16]
    upper_mm: [68, 46, 20]
  depth_per_level_mm: 4
  radial_step_mm: 9
  pass_direction: +x
  stripe_direction: -y

spindle:                             # a 12 mm end mill, 40 mm stick-out: 2200 Hz, 1.5e7 N/m, zeta 0.03
  x: {natural_frequency_hz: 2200, stiffness_n_per_m: 1.5e7, damping_ratio: 0.03}
  y: {natural_frequency_hz: 2200, stiffness_n_per_m: 1.5e7, damping_ratio: 0.03}

fixture_damping:                     # zeta = 0.03 at 500 Hz and at 3 kHz
  rayleigh_alpha_per_s: 161.6
  rayleigh_beta_s: 2.728e-6

optimizer:
  method: rays
  lower_bound_n: 20                  # small clamps: the answers lie far below the nominal 600-800 N
  upper_bound_n: 3000
  bound_growth_factor: 1.5
  upper_bound_ceiling_n: 24000
  grid_tolerance_n: 1.0
  seed: 0

analysis:
  criterion: nonlinear               # certified: the arbiter on the reduced FE workpiece (docs/model.md 7.5)
  sample_spacing_mm: 17              # 9 positions along a 136 mm pass
  steps_per_tooth: 64
  harmonics: 8                       # tooth harmonics, up to 5.8 kHz: the reduction keeps modes above it
  modes: 6
  lobes_min_rpm: 6000
  lobes_max_rpm: 30000
  flexible:
    element_size_mm: 8
    patch_half_size_mm: 4
    modes: 24
    wall_elements: 2
