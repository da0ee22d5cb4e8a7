# A 300 mm concrete cube on a trolley, cracked by bolt pull-out: radial cracks run from the bolt
# over the top face and down the sides (widest at the bolt), plus a circumferential crack around it.
name: block
geometry_seed: 11

rig:
  file: ../rigs/paper-rig.yaml

trajectory:
  center: [0.0, 0.0, 0.0]
  radius_x: 0.75
  radius_y: 0.75
  height: 1.05                # [m] above the top face (0.85) to see the radial cracks
  height_amplitude: 0.15
  duration_s: 90.0
  static_start_s: 2.0
  loops: 1.0
  tremor_amplitude_m: 0.003
  tremor_amplitude_deg: 0.3
  look_at: [0.0, 0.0, 0.75]

light:
  direction: [-0.2, 0.4, -1.0]
  intensity: 0.65
  ambient: 0.35
  headlight: 0.05

materials:
  - {name: concrete, type: concrete, albedo: [0.60, 0.59, 0.56], grain: 0.07, grain_mm: 1.0,
     stains: 0.12, stain_mm: 120, pores: 0.025, pore_mm: 0.7, lidar_reflectivity: 0.35, lidar_albedo: 1}
  - {name: steel, type: plain, albedo: [0.40, 0.41, 0.43], lidar_reflectivity: 0.5, lidar_albedo: 1, concrete: false}
  - {name: trolley-blue, type: plain, albedo: [0.08, 0.18, 0.45], lidar_reflectivity: 0.25, lidar_albedo: 1, concrete: false}
  - {name: floor, type: concrete, albedo: [0.30, 0.30, 0.30], grain: 0.12, grain_mm: 3.0, stains: 0.2,
     stain_mm: 400, pores: 0.0, lidar_reflectivity: 0.2, lidar_albedo: 1, concrete: false}
  - {name: wall, type: plain, albedo: [0.8, 0.8, 0.78], lidar_reflectivity: 0.6, lidar_albedo: 1, concrete: false}

primitives:
  - {name: cube, type: box, center: [0.0, 0.0, 0.70], size: [0.30, 0.30, 0.30], material: concrete, object: true}
  - {name: bolt, type: cylinder, center: [0.0, 0.0, 0.88], radius: 0.012, height: 0.08, material: steel}
  - {name: bolt-plate, type: cylinder, center: [0.0, 0.0, 0.9225], radius: 0.03, height: 0.005, material: steel}
  - {name: trolley-deck, type: box, center: [0.0, 0.0, 0.535], size: [0.70, 0.45, 0.03], material: trolley-blue}
  - {name: leg-1, type: cylinder, center: [0.32, 0.2, 0.26], radius: 0.015, height: 0.52, material: steel}
  - {name: leg-2, type: cylinder, center: [-0.32, 0.2, 0.26], radius: 0.015, height: 0.52, material: steel}
  - {name: leg-3, type: cylinder, center: [0.32, -0.2, 0.26], radius: 0.015, height: 0.52, material: steel}
  - {name: leg-4, type: cylinder, center: [-0.32, -0.2, 0.26], radius: 0.015, height: 0.52, material: steel}
  - {name: shelf, type: box, center: [0.0, 0.0, 0.15], size: [0.66, 0.42, 0.02], material: trolley-blue}
  - {name: floor, type: plane, center: [0.0, 0.0, 0.0], size: [20.0, 20.0], material: floor}
  - {name: wall-a, type: box, center: [0.0, 3.0, 1.5], size: [8.0, 0.2, 3.0], material: wall}
  - {name: wall-b, type: box, center: [3.5, 0.0, 1.5], size: [0.2, 6.0, 3.0], material: wall}
  - {name: rack, type: box, center: [-2.0, 2.0, 0.9], size: [1.2, 0.5, 1.8], material: steel}

cracks:
  - {name: R1, host: cube, points: [[0.0193, 0.0052, 0.8500], [0.0825, 0.0221, 0.8500], [0.1500, 0.0402, 0.8500], [0.1500, 0.0402, 0.7300]],
     width_mm: [1.40, 0.90, 0.40, 0.1], depth_mm: [30, 20, 10, 1], meander_mm: 2.5, meander_wavelength_mm: 45}
  - {name: R2, host: cube, points: [[0.0035, 0.0197, 0.8500], [0.0145, 0.0825, 0.8500], [0.0264, 0.1500, 0.8500], [0.0264, 0.1500, 0.7600]],
     width_mm: [1.20, 0.70, 0.30, 0.1], depth_mm: [30, 20, 10, 1], meander_mm: 2.5, meander_wavelength_mm: 45}
  - {name: R3, host: cube, points: [[-0.0170, 0.0106, 0.8500], [-0.0825, 0.0516, 0.8500], [-0.1500, 0.0937, 0.8500], [-0.1500, 0.0937, 0.7100]],
     width_mm: [1.60, 1.00, 0.50, 0.1], depth_mm: [30, 20, 10, 1], meander_mm: 2.5, meander_wavelength_mm: 45}
  - {name: R4, host: cube, points: [[-0.0164, -0.0115, 0.8500], [-0.0825, -0.0578, 0.8500], [-0.1500, -0.1050, 0.8500], [-0.1500, -0.1050, 0.7900]],
     width_mm: [0.90, 0.50, 0.25, 0.1], depth_mm: [30, 20, 10, 1], meander_mm: 2.5, meander_wavelength_mm: 45}
  - {name: R5, host: cube, points: [[0.0075, -0.0185, 0.8500], [0.0333, -0.0825, 0.8500], [0.0606, -0.1500, 0.8500], [0.0606, -0.1500, 0.7500]],
     width_mm: [1.10, 0.60, 0.30, 0.1], depth_mm: [30, 20, 10, 1], meander_mm: 2.5, meander_wavelength_mm: 45}
  # Circumferential crack of the pull-out cone around the bolt.
  - {name: ring, host: cube, points: [[0.06, 0.0, 0.85], [0.042, 0.045, 0.85], [-0.005, 0.065, 0.85],
       [-0.05, 0.04, 0.85], [-0.062, -0.01, 0.85], [-0.035, -0.052, 0.85], [0.015, -0.06, 0.85], [0.05, -0.03, 0.85]],
     width_mm: [0.5, 0.7, 0.8, 0.6, 0.4, 0.5, 0.6, 0.45], depth_mm: 15, meander_mm: 1.5, meander_wavelength_mm: 30}

distractors:
  - {name: M1, type: marker, host: cube, center: [0.15, -0.06, 0.80], diameter_mm: 25}
  - {name: M2, type: marker, host: cube, center: [-0.09, 0.09, 0.85], diameter_mm: 25}
  - {name: P1, type: pen, host: cube, points: [[-0.12, -0.15, 0.82], [-0.03, -0.15, 0.82]], width_mm: 0.8, color: [0.4, 0.05, 0.05]}
  - {name: S1, type: shadow, host: cube, points: [[-0.15, 0.12, 0.85], [0.05, 0.15, 0.85]], width_mm: 15, darkening: 0.6}
