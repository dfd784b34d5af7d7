# A shop floor's uncertainty set for the pocket examples: apply it to any configuration with
#   clampopt optimize configs/pocket.yaml --uncertainty configs/uncertainty/shop-floor.yaml
# Typical ranges and their sources: docs/robustness.md. Relative scatters are fractions (+-).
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
