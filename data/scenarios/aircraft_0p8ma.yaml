# Aircraft case of sec. 5.1: level flight at sea level, 0.8 Ma, chaffs launched at
# 25 m/s perpendicular to the fuselage (taken as horizontal, +z). No ground.
name: aircraft_0p8ma
description: Aircraft release, paper sec. 5.1 (Figs. 20-23)
seed: 1
chaff:
  count: 1000
  side_a_m: 0.025
  side_b_m: 0.030
  thickness_m: 1.0e-4
  density_kg_m3: 2700.0  # aluminium-like foil (docs/validation.md)
atmosphere:
  altitude_m: 0.0
carrier:
  mach: 0.8
  direction: [1.0, 0.0, 0.0]
  # its body and exhaust plume in the rendered frames (docs/rendering.md, "The carrier")
  signature: {enabled: true, preset: aircraft}
launcher:
  position_m: [0.0, 0.0, 0.0]
  direction: [0.0, 0.0, 1.0]
  speed_m_s: 25.0
  speed_dispersion_m_s: 1.0  # not given in the paper; scatters a line of gliders (docs/validation.md)
  stack_spacing_m: 2.0e-4  # 0.1 mm foils, 0.1 mm apart (docs/validation.md)
  attitude:
    frame: tube  # angles taken about the tube axis, as for the sled's upright tube
aero:
  mach_scaling: none  # Table 1's Ma 0.6 coefficients at any Mach (docs/validation.md)
  preset: paper  # reproduces the paper's clouds; physical: the plate model (docs/model.md, "Presets")
interference:  # sec. 3.2, the rules of docs/model.md (calibration: docs/validation.md)
  enabled: true
  combine: product  # each wake in front passes 1 - c_k (docs/model.md)
  overlap_reference: full_disc
  distance_branch: smooth
  every_step_until_s: 0.05  # every step while the stack separates (docs/validation.md)
  every_steps: 8  # then every 0.4 ms: extents within 0.5 % of refreshing every step
rotation:
  model: scalar_j
  substeps: 1
ground:
  enabled: false
time:
  duration_s: 2.0
  dt_s: 5.0e-5
  output_interval_s: 0.05
# Inputs the paper leaves open, drawn by `taichi-chaff predict`; ranges and their
# sources: docs/prediction.md, "The shipped ranges".
uncertainty:
  - {key: chaff.density_kg_m3, dist: uniform, low: 2550.0, high: 2850.0,
     source: aluminium alloys and their coating (docs/prediction.md)}
  - {key: chaff.thickness_m, dist: truncnormal, mean: 1.0e-4, sd: 5.0e-6, low: 9.0e-5, high: 1.1e-4,
     source: foil gauge tolerance of +-10 % (docs/prediction.md)}
  - {key: launcher.speed_m_s, dist: normal, mean: 25.0, sd: 1.25,
     source: one launch speed given; 5 % (docs/prediction.md)}
  - {key: launcher.speed_dispersion_m_s, dist: uniform, low: 0.5, high: 2.0,
     source: not given; around the shipped 1 m/s (docs/validation.md)}
  - {key: launcher.stack_spacing_m, dist: lognormal, median: 2.0e-4, sigma: 0.5,
     source: not given; 0.1-0.5 mm (docs/validation.md)}
  - {key: launcher.omega_dispersion_rad_s, dist: uniform, low: 0.0, high: 500.0,
     source: no spin given (docs/validation.md)}
  - {key: aero.cy_max, dist: normal, mean: 1.1569, sd: 0.058,
     source: one wind-tunnel test at Ma 0.6; 5 % (docs/prediction.md)}
  - {key: aero.cx0, dist: uniform, low: 0.005, high: 0.015, source: an estimate (docs/aero_table.md)}
