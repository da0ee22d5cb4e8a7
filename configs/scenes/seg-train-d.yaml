# Fourth training scene (docs/segmentation.md): board-formed concrete. Many straight formwork
# joints (plank lines) and narrow shadow lines as hard negatives, thin cracks (0.08-0.8 mm)
# crossing them as positives, so the model learns that long straight dark lines are not cracks.
# Never used for evaluation: the walkway-slab and demo scenes are held out.
name: seg-train-d
geometry_seed: 404

rig:
  file: ../rigs/paper-rig.yaml
  camera_rate_hz: 1.5

trajectory:
  center: [0.0, 0.0, 0.0]
  radius_x: 1.05
  radius_y: 0.70
  height: 0.68
  height_amplitude: 0.32
  duration_s: 30.0
  static_start_s: 1.0
  loops: 1.0
  tremor_amplitude_m: 0.004
  tremor_amplitude_deg: 0.5
  look_at: [0.0, 0.0, 0.55]

light:
  direction: [0.5, -0.2, -1.0]
  intensity: 0.8
  ambient: 0.28
  headlight: 0.08
  exposure: 0.7

materials:
  - {name: concrete, type: concrete, albedo: [0.66, 0.65, 0.62], grain: 0.09, grain_mm: 1.4,
     stains: 0.25, stain_mm: 90, pores: 0.04, pore_mm: 1.2, lidar_reflectivity: 0.35}
  - {name: asphalt, type: concrete, albedo: [0.18, 0.18, 0.19], grain: 0.25, grain_mm: 4.0,
     stains: 0.2, stain_mm: 500, pores: 0.0, lidar_reflectivity: 0.12, concrete: false}
  - {name: steel, type: plain, albedo: [0.30, 0.31, 0.33], lidar_reflectivity: 0.5, concrete: false}
  - {name: brick, type: concrete, albedo: [0.50, 0.30, 0.22], grain: 0.15, grain_mm: 8.0, stains: 0.2,
     stain_mm: 200, pores: 0.0, lidar_reflectivity: 0.3, concrete: false}

primitives:
  - {name: slab, type: box, center: [0.0, 0.0, 0.55], size: [1.00, 0.45, 0.12], material: concrete, object: true}
  - {name: support-a, type: box, center: [-0.42, 0.0, 0.245], size: [0.10, 0.55, 0.49], material: steel}
  - {name: support-b, type: box, center: [0.42, 0.0, 0.245], size: [0.10, 0.55, 0.49], material: steel}
  - {name: ground, type: plane, center: [0.0, 0.0, 0.0], size: [20.0, 20.0], material: asphalt}
  - {name: wall-north, type: box, center: [0.0, 3.0, 1.5], size: [8.0, 0.25, 3.0], material: brick}
  - {name: wall-east, type: box, center: [4.0, 0.0, 1.5], size: [0.25, 6.0, 3.0], material: brick}
cracks:
  - {name: D1, host: slab, points: [[-0.450, -0.150, 0.610], [-0.250, -0.050, 0.610], [-0.050, 0.020, 0.610], [0.150, 0.100, 0.610]], width_mm: [0.10, 0.25, 0.40, 0.20], depth_mm: 3, meander_mm: 3, meander_wavelength_mm: 50}
  - {name: D2, host: slab, points: [[0.050, -0.225, 0.610], [0.120, -0.050, 0.610], [0.220, 0.100, 0.610], [0.300, 0.225, 0.610], [0.310, 0.225, 0.550]], width_mm: [0.15, 0.30, 0.60, 0.40, 0.25], depth_mm: 5, meander_mm: 3, meander_wavelength_mm: 40}
  - {name: D3, host: slab, points: [[-0.400, 0.225, 0.610], [-0.380, 0.100, 0.610], [-0.330, -0.020, 0.610]], width_mm: [0.08, 0.12, 0.10], depth_mm: 0.8, meander_mm: 2, meander_wavelength_mm: 30}
  - {name: D4, host: slab, points: [[0.350, -0.200, 0.610], [0.420, -0.050, 0.610], [0.450, 0.120, 0.610]], width_mm: [0.10, 0.15, 0.12], depth_mm: 1, meander_mm: 1.5, meander_wavelength_mm: 25}
  - {name: D5, host: slab, points: [[-0.200, -0.225, 0.610], [-0.190, -0.225, 0.570], [-0.160, -0.225, 0.530], [-0.150, -0.225, 0.490]], width_mm: [0.30, 0.50, 0.80, 0.60], depth_mm: 8, meander_mm: 2.5, meander_wavelength_mm: 45}
  - {name: D6, host: slab, points: [[0.100, 0.225, 0.600], [0.130, 0.225, 0.560], [0.180, 0.225, 0.500]], width_mm: [0.12, 0.20, 0.15], depth_mm: 1.5, meander_mm: 2, meander_wavelength_mm: 35}
  - {name: D7, host: slab, points: [[-0.050, -0.225, 0.600], [0.020, -0.225, 0.550], [0.060, -0.225, 0.510]], width_mm: [0.10, 0.14, 0.10], depth_mm: 1, meander_mm: 1.5, meander_wavelength_mm: 30}
  - {name: D8, host: slab, points: [[-0.300, -0.200, 0.490], [-0.280, 0.000, 0.490], [-0.250, 0.200, 0.490]], width_mm: [0.20, 0.35, 0.25], depth_mm: 4, meander_mm: 3, meander_wavelength_mm: 50}
distractors:
  - {name: J1, type: joint, host: slab, points: [[-0.460, -0.223, 0.610], [-0.460, 0.223, 0.610]], width_mm: 1.0, depth_mm: 1.0}
  - {name: J2, type: joint, host: slab, points: [[-0.380, -0.223, 0.610], [-0.380, 0.223, 0.610]], width_mm: 1.0, depth_mm: 1.4}
  - {name: J3, type: joint, host: slab, points: [[-0.283, -0.223, 0.610], [-0.283, 0.223, 0.610]], width_mm: 1.7, depth_mm: 0.6}
  - {name: J4, type: joint, host: slab, points: [[-0.159, -0.223, 0.610], [-0.159, 0.223, 0.610]], width_mm: 2.3, depth_mm: 1.2}
  - {name: J5, type: joint, host: slab, points: [[-0.052, -0.223, 0.610], [-0.052, 0.223, 0.610]], width_mm: 1.2, depth_mm: 1.3}
  - {name: J6, type: joint, host: slab, points: [[0.065, -0.223, 0.610], [0.065, 0.223, 0.610]], width_mm: 1.2, depth_mm: 0.6}
  - {name: J7, type: joint, host: slab, points: [[0.170, -0.223, 0.610], [0.170, 0.223, 0.610]], width_mm: 1.1, depth_mm: 1.1}
  - {name: J8, type: joint, host: slab, points: [[0.264, -0.223, 0.610], [0.264, 0.223, 0.610]], width_mm: 0.9, depth_mm: 0.9}
  - {name: J9, type: joint, host: slab, points: [[0.384, -0.223, 0.610], [0.384, 0.223, 0.610]], width_mm: 2.0, depth_mm: 0.7}
  - {name: J10, type: joint, host: slab, points: [[0.467, -0.223, 0.610], [0.467, 0.223, 0.610]], width_mm: 1.0, depth_mm: 2.0}
  - {name: J11, type: joint, host: slab, points: [[-0.490, -0.225, 0.525], [0.490, -0.225, 0.525]], width_mm: 1.8, depth_mm: 1.0}
  - {name: J12, type: joint, host: slab, points: [[-0.490, -0.225, 0.555], [0.490, -0.225, 0.555]], width_mm: 2.2, depth_mm: 0.5}
  - {name: J13, type: joint, host: slab, points: [[-0.490, -0.225, 0.585], [0.490, -0.225, 0.585]], width_mm: 2.1, depth_mm: 1.3}
  - {name: J14, type: joint, host: slab, points: [[-0.490, 0.225, 0.525], [0.490, 0.225, 0.525]], width_mm: 1.3, depth_mm: 1.2}
  - {name: J15, type: joint, host: slab, points: [[-0.490, 0.225, 0.555], [0.490, 0.225, 0.555]], width_mm: 1.3, depth_mm: 1.1}
  - {name: J16, type: joint, host: slab, points: [[-0.490, 0.225, 0.585], [0.490, 0.225, 0.585]], width_mm: 1.2, depth_mm: 0.6}
  - {name: J17, type: joint, host: slab, points: [[-0.490, -0.150, 0.490], [0.490, -0.150, 0.490]], width_mm: 2.5, depth_mm: 0.6}
  - {name: J18, type: joint, host: slab, points: [[-0.490, -0.050, 0.490], [0.490, -0.050, 0.490]], width_mm: 1.2, depth_mm: 0.7}
  - {name: J19, type: joint, host: slab, points: [[-0.490, 0.050, 0.490], [0.490, 0.050, 0.490]], width_mm: 1.7, depth_mm: 0.6}
  - {name: J20, type: joint, host: slab, points: [[-0.490, 0.150, 0.490], [0.490, 0.150, 0.490]], width_mm: 0.9, depth_mm: 0.8}
  - {name: S1, type: shadow, host: slab, points: [[-0.49, -0.10, 0.610], [0.49, -0.06, 0.610]], width_mm: 6, darkening: 0.45}
  - {name: S2, type: shadow, host: slab, points: [[-0.49, -0.225, 0.60], [0.49, -0.225, 0.60]], width_mm: 5, darkening: 0.5}
  - {name: S3, type: shadow, host: slab, points: [[-0.49, 0.225, 0.505], [0.49, 0.225, 0.505]], width_mm: 8, darkening: 0.4}
  - {name: P1, type: pen, host: slab, points: [[-0.10, 0.12, 0.610], [0.20, 0.20, 0.610]], width_mm: 0.5, color: [0.05, 0.06, 0.1]}
  - {name: M1, type: marker, host: slab, center: [0.0, -0.12, 0.610], diameter_mm: 25}
