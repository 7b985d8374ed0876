# The rocket-sled test of sec. 5.2 (sled_0p7ma) with the physical preset and the launch
# stack as one packet that sheds its foils (docs/model.md, "Packets"): every coefficient
# cited, nothing fitted to cloud sizes (docs/validation.md, "Packets").
name: sled_0p7ma_packets
description: Rocket-sled test, paper sec. 5.2, physical preset with packets
seed: 1
chaff:
  count: 1000
  side_a_m: 0.025
  side_b_m: 0.030
  thickness_m: 1.0e-4
  density_kg_m3: 2700.0  # aluminium-like foil (docs/validation.md)
atmosphere:
  altitude_m: 0.0
  temperature_offset_k: 0.0
  wind_m_s: [0.0, 0.0, 0.0]
carrier:
  mach: 0.7
  direction: [1.0, 0.0, 0.0]
  # its body and exhaust plume in the rendered frames (docs/rendering.md, "The carrier")
  signature: {enabled: true, preset: sled}
launcher:
  position_m: [0.0, 1.5, 0.0]
  direction: [0.0, 1.0, 0.0]
  speed_m_s: 25.0
  speed_dispersion_m_s: 1.0  # not given in the paper; scatters a line of gliders (docs/validation.md)
  stack_spacing_m: 2.0e-4  # 0.1 mm foils, 0.1 mm apart (docs/validation.md)
  attitude:
    distribution: uniform
    frame: tube  # the upright tube: the same as the ground axes of eqs. (3)-(5)
    pitch_deg: [-90.0, 90.0]
    yaw_deg: [-90.0, 90.0]
    roll_deg: [-90.0, 90.0]
  omega_rad_s: [0.0, 0.0, 0.0]
  omega_dispersion_rad_s: 0.0
aero:
  enabled: true
  table: null
  mach_scaling: none  # Table 1's Ma 0.6 coefficients at any Mach (docs/validation.md)
  preset: physical  # the plate model (docs/model.md, "Presets")
  damping: strip
packets:  # the launch stack as one brick (docs/model.md, "Packets"); schema defaults
  enabled: true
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
  enabled: true
  height_m: 0.0
time:
  duration_s: 2.0
  dt_s: 5.0e-5
  output_interval_s: 0.05
# The two SC7700MW imagers of sec. 5.2 / Fig. 24: mid-track, 500 m from the track.
# The paper gives nothing more; assumed here (docs/rendering.md): both on the z = +500 m
# side (so that the sled, ignited at the far left, runs left to right in the image),
# 1.5 m high, 2 m apart, looking at the launch point, one with a 25 mm lens (192 x 154 m
# field at 500 m, for the whole cloud) and one with a 50 mm lens (15 cm pixels).
cameras:
  - name: imager_1
    position_m: [-1.0, 1.5, 500.0]
    look_at_m: [0.0, 1.5, 0.0]
    focal_length_m: 0.025
  - name: imager_2
    position_m: [1.0, 1.5, 500.0]
    look_at_m: [0.0, 1.5, 0.0]
    focal_length_m: 0.05
burn:
  ignition_delay_s: 0.02
  rise_s: 0.05
  plateau_temperature_k: 900.0
  plateau_s: 1.5
  decay_s: 0.5
  emissivity: 0.85
scene:
  sky: {temperature_k: 260.0}
  ground: {temperature_k: 295.0}
  extinction_per_km: 0.5
  path_radiance: isothermal
  occlusion: false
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
  - {key: packets.cd_end, dist: uniform, low: 0.8, high: 1.17,
     source: a long prism end-on to a thin plate (Hoerner 1965; docs/model.md)}
  - {key: packets.cd_side, dist: uniform, low: 0.9, high: 2.0,
     source: finite to two-dimensional rectangular prisms across the flow (Hoerner 1965)}
  - {key: packets.face_cp, dist: uniform, low: -1.0, high: -0.2,
     source: base pressures of blunt bodies and plates (Hoerner 1965; docs/model.md)}
  - {key: packets.release_chords, dist: lognormal, median: 1.0, sigma: 0.35,
     source: "derived order of magnitude: 0.5-2 chords (docs/model.md)"}
