# Third training scene (thinner cracks, other light, closer stand-off) for the crack segmentation model's simulator domain (docs/segmentation.md): a
# different slab (1200 x 400 x 100 mm), other crack layouts, widths 0.08-2.2 mm, diagonal and
# curved cracks, and the same kinds of distractors (markers, pen lines, joints, shadows) elsewhere.
# Never used for evaluation: the walkway-slab and demo scenes are held out.
name: seg-train-c
geometry_seed: 303

rig:
  file: ../rigs/paper-rig.yaml
  camera_rate_hz: 1.5

trajectory:
  center: [0.0, 0.0, 0.0]
  radius_x: 1.25
  radius_y: 0.62
  height: 0.70
  height_amplitude: 0.30
  duration_s: 30.0
  static_start_s: 1.0
  loops: 1.0
  tremor_amplitude_m: 0.004
  tremor_amplitude_deg: 0.5
  look_at: [0.0, 0.0, 0.55]

light:
  direction: [0.1, 0.6, -1.0]
  intensity: 0.75
  ambient: 0.25
  headlight: 0.08
  exposure: 0.7

materials:
  - {name: concrete, type: concrete, albedo: [0.56, 0.55, 0.52], grain: 0.08, grain_mm: 1.2,
     stains: 0.22, stain_mm: 120, pores: 0.035, pore_mm: 1.0, lidar_reflectivity: 0.35}
  - {name: asphalt, type: concrete, albedo: [0.18, 0.18, 0.19], grain: 0.25, grain_mm: 4.0,
     stains: 0.2, stain_mm: 500, pores: 0.0, lidar_reflectivity: 0.12, concrete: false}
  - {name: steel, type: plain, albedo: [0.30, 0.31, 0.33], lidar_reflectivity: 0.5, concrete: false}
  - {name: brick, type: concrete, albedo: [0.50, 0.30, 0.22], grain: 0.15, grain_mm: 8.0, stains: 0.2,
     stain_mm: 200, pores: 0.0, lidar_reflectivity: 0.3, concrete: false}

primitives:
  - {name: slab, type: box, center: [0.0, 0.0, 0.55], size: [1.20, 0.40, 0.10], material: concrete, object: true}
  - {name: support-a, type: box, center: [-0.50, 0.0, 0.25], size: [0.10, 0.50, 0.50], material: steel}
  - {name: support-b, type: box, center: [0.50, 0.0, 0.25], size: [0.10, 0.50, 0.50], material: steel}
  - {name: ground, type: plane, center: [0.0, 0.0, 0.0], size: [20.0, 20.0], material: asphalt}
  - {name: wall-north, type: box, center: [0.0, 3.0, 1.5], size: [8.0, 0.25, 3.0], material: brick}
  - {name: wall-east, type: box, center: [4.0, 0.0, 1.5], size: [0.25, 6.0, 3.0], material: brick}

cracks:
  - name: A1
    host: slab
    points: [[-0.30, -0.20, 0.60], [-0.27, 0.0, 0.60], [-0.22, 0.20, 0.60], [-0.215, 0.20, 0.50], [-0.20, 0.0, 0.50], [-0.19, -0.20, 0.50], [-0.30, -0.20, 0.60]]
    width_mm: [0.2, 0.3, 0.45, 1.0, 1.4, 0.9, 0.3]
    depth_mm: [6, 8, 10, 20, 25, 18, 6]
    meander_mm: 4
    meander_wavelength_mm: 60
  - name: A2
    host: slab
    points: [[0.05, -0.20, 0.60], [0.10, -0.05, 0.60], [0.12, 0.10, 0.60], [0.16, 0.20, 0.60], [0.165, 0.20, 0.54]]
    width_mm: [0.2, 0.25, 0.3, 0.25, 0.2]
    depth_mm: [2, 4, 6, 4, 2]
    meander_mm: 3
    meander_wavelength_mm: 45
  - name: A3
    host: slab
    points: [[0.35, 0.20, 0.60], [0.37, 0.20, 0.50], [0.38, 0.0, 0.50], [0.36, -0.20, 0.50], [0.35, -0.20, 0.60]]
    width_mm: [0.3, 0.5, 0.8, 0.4, 0.25]
    depth_mm: [4, 12, 15, 10, 3]
    meander_mm: 2.5
    meander_wavelength_mm: 80
  - {name: AH1, host: slab, points: [[-0.50, -0.10, 0.60], [-0.45, 0.0, 0.60], [-0.38, 0.05, 0.60]],
     width_mm: [0.08, 0.12, 0.1], depth_mm: 0.8, meander_mm: 2.0, meander_wavelength_mm: 30}
  - {name: AH2, host: slab, points: [[-0.05, 0.20, 0.59], [0.0, 0.20, 0.55], [0.02, 0.20, 0.51]],
     width_mm: [0.12, 0.15, 0.1], depth_mm: 1.0, meander_mm: 1.5, meander_wavelength_mm: 25}
  - {name: AH3, host: slab, points: [[0.20, -0.20, 0.59], [0.26, -0.20, 0.56], [0.30, -0.20, 0.53]],
     width_mm: 0.1, depth_mm: 0.8, meander_mm: 1.0, meander_wavelength_mm: 35}

distractors:
  - {name: M1, type: marker, host: slab, center: [-0.25, 0.08, 0.60], diameter_mm: 25}
  - {name: M2, type: marker, host: slab, center: [0.14, -0.20, 0.56], diameter_mm: 30}
  - {name: M3, type: marker, host: slab, center: [0.40, 0.10, 0.60], diameter_mm: 20}
  - {name: P1, type: pen, host: slab, points: [[-0.10, -0.18, 0.60], [-0.02, 0.15, 0.60]], width_mm: 0.6, color: [0.05, 0.08, 0.3]}
  - {name: P2, type: pen, host: slab, points: [[0.25, 0.20, 0.59], [0.30, 0.20, 0.59]], width_mm: 0.5, color: [0.05, 0.05, 0.08]}
  - {name: P3, type: pen, host: slab, points: [[0.45, -0.15, 0.60], [0.52, 0.12, 0.60]], width_mm: 0.8, color: [0.4, 0.05, 0.05]}
  - {name: J1, type: joint, host: slab, points: [[-0.59, -0.20, 0.53], [0.59, -0.20, 0.53]], width_mm: 1.5, depth_mm: 1.0}
  - {name: J2, type: joint, host: slab, points: [[-0.55, -0.20, 0.60], [-0.55, 0.20, 0.60]], width_mm: 2.5, depth_mm: 2.0}
  - {name: S1, type: shadow, host: slab, points: [[-0.10, -0.20, 0.60], [0.30, 0.20, 0.60]], width_mm: 15, darkening: 0.5}
  - {name: S2, type: shadow, host: ground, points: [[-1.0, -0.5, 0.0], [1.0, -0.3, 0.0]], width_mm: 40, darkening: 0.6}
