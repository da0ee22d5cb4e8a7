# Demo: a short, small version of walkway-slab that `crackscan demo` simulates in well under a
# minute on two cores: an 800 mm slab with two cracks over all four faces, one hairline crack, two
# markers, a pen line; 12 s, images at 1/5 resolution (819 x 600), 2 images per second.
name: demo
geometry_seed: 3

rig:
  file: ../rigs/paper-rig.yaml
  image_scale: 0.2
  camera_rate_hz: 2.0
  supersampling: 4

trajectory:
  center: [0.0, 0.0, 0.0]
  radius_x: 0.85
  radius_y: 0.65
  height: 0.66
  height_amplitude: 0.22
  duration_s: 12.0
  static_start_s: 1.0
  loops: 1.0
  tremor_amplitude_m: 0.002
  tremor_amplitude_deg: 0.2
  look_at: [0.0, 0.0, 0.56]

light:
  direction: [0.3, 0.2, -1.0]
  intensity: 0.65
  ambient: 0.35
  headlight: 0.05

materials:
  - {name: concrete, type: concrete, albedo: [0.58, 0.57, 0.54], grain: 0.07, grain_mm: 1.2,
     stains: 0.15, stain_mm: 150, pores: 0.02, pore_mm: 0.8, lidar_reflectivity: 0.35, lidar_albedo: 1}
  - {name: asphalt, type: concrete, albedo: [0.16, 0.16, 0.17], grain: 0.25, grain_mm: 4.0,
     stains: 0.2, stain_mm: 500, pores: 0.0, lidar_reflectivity: 0.12, lidar_albedo: 1, concrete: false}
  - {name: steel, type: plain, albedo: [0.35, 0.36, 0.38], lidar_reflectivity: 0.5, lidar_albedo: 1, concrete: false}
  - {name: brick, type: concrete, albedo: [0.55, 0.28, 0.20], grain: 0.15, grain_mm: 8.0, stains: 0.2,
     stain_mm: 200, pores: 0.0, lidar_reflectivity: 0.3, lidar_albedo: 1, concrete: false}

primitives:
  - {name: slab, type: box, center: [0.0, 0.0, 0.56], size: [0.80, 0.30, 0.08], material: concrete, object: true}
  - {name: support-a, type: box, center: [-0.32, 0.0, 0.26], size: [0.08, 0.36, 0.52], material: steel}
  - {name: support-b, type: box, center: [0.32, 0.0, 0.26], size: [0.08, 0.36, 0.52], material: steel}
  - {name: ground, type: plane, center: [0.0, 0.0, 0.0], size: [20.0, 20.0], material: asphalt}
  - {name: wall-north, type: box, center: [0.0, 3.0, 1.5], size: [8.0, 0.25, 3.0], material: brick}
  - {name: wall-west, type: box, center: [-3.5, 0.0, 1.5], size: [0.25, 6.0, 3.0], material: brick}
  - {name: column, type: cylinder, center: [2.0, 1.5, 1.5], radius: 0.25, height: 3.0, material: concrete}

cracks:
  - name: C1
    host: slab
    points: [[-0.12, -0.15, 0.6], [-0.115, 0, 0.6], [-0.11, 0.15, 0.6], [-0.108, 0.15, 0.52], [-0.104, 0, 0.52], [-0.102, -0.15, 0.52], [-0.10, -0.15, 0.6]]
    width_mm: [0.3, 0.25, 0.4, 1.2, 1.6, 1.1, 0.35]
    depth_mm: [5, 4, 6, 18, 22, 18, 5]
    meander_mm: 3
    meander_wavelength_mm: 70
  - name: C2
    host: slab
    points: [[0.14, -0.15, 0.6], [0.146, 0, 0.6], [0.15, 0.15, 0.6], [0.152, 0.15, 0.52], [0.156, 0, 0.52], [0.158, -0.15, 0.52], [0.16, -0.15, 0.6]]
    width_mm: [0.2, 0.2, 0.3, 0.8, 1.0, 0.7, 0.25]
    depth_mm: [3, 3, 4, 12, 15, 12, 4]
    meander_mm: 2
    meander_wavelength_mm: 70
  - {name: H1, host: slab, points: [[0.0, -0.15, 0.60], [0.01, -0.06, 0.60], [0.03, 0.02, 0.60]],
     width_mm: [0.15, 0.12, 0.08], depth_mm: [1.5, 1.0, 0.5], meander_mm: 1.5, meander_wavelength_mm: 40}

distractors:
  - {name: M1, type: marker, host: slab, center: [-0.07, -0.05, 0.60], diameter_mm: 25}
  - {name: M2, type: marker, host: slab, center: [0.19, 0.15, 0.57], diameter_mm: 25}
  - {name: P1, type: pen, host: slab, points: [[0.25, -0.12, 0.60], [0.25, 0.12, 0.60]], width_mm: 0.7, color: [0.05, 0.08, 0.3]}
  - {name: S1, type: shadow, host: slab, points: [[-0.30, -0.15, 0.60], [-0.24, 0.15, 0.60]], width_mm: 12, darkening: 0.55}
