# The paper's walkway slab (docs/scene-format.md): a reinforced-concrete slab 1580 x 300 x 80 mm on
# two supports, four main flexural cracks (0.2-1.8 mm) that run over all four faces (top, +y side,
# bottom, -y side), hairline cracks, yellow reflective markers beside some cracks, pen lines, a
# formwork joint, a cable shadow, and surroundings (ground, walls, a column, boxes) for the LiDAR.
# The rig circles the slab counter-clockwise for about 2 minutes, dipping below the slab's bottom.
name: walkway-slab
geometry_seed: 7

rig:
  file: ../rigs/paper-rig.yaml   # sensors; any key of the rig file may be overridden here

trajectory:
  center: [0.0, 0.0, 0.0]     # [m] the path circles this point
  radius_x: 1.30              # [m] ellipse semi-axes: 0.5-0.55 m stand-off from the ends and sides
  radius_y: 0.70
  height: 0.62                # [m] mean camera height (slab top at 0.60, bottom at 0.52)
  height_amplitude: 0.28      # [m] the operator crouches to see the bottom face
  duration_s: 120.0
  static_start_s: 2.0
  loops: 1.0
  tremor_amplitude_m: 0.003
  tremor_amplitude_deg: 0.3
  look_at: [0.0, 0.0, 0.56]   # [m] slab centre

light:
  direction: [0.3, 0.2, -1.0]  # overcast sky from above, slightly oblique
  intensity: 0.65
  ambient: 0.35
  headlight: 0.05             # ring light on the rig (irradiance at 1 m, 1/r^2): lights the bottom face
  exposure: 0.75

materials:
  - {name: concrete, type: concrete, albedo: [0.58, 0.57, 0.54], grain: 0.07, grain_mm: 1.2,
     stains: 0.15, stain_mm: 180, pores: 0.02, pore_mm: 0.8, lidar_reflectivity: 0.35, lidar_albedo: 1}
  - {name: old-concrete, type: concrete, albedo: [0.50, 0.50, 0.48], grain: 0.09, grain_mm: 2.0,
     stains: 0.25, stain_mm: 300, pores: 0.03, pore_mm: 1.2, lidar_reflectivity: 0.30, lidar_albedo: 1}
  - {name: asphalt, type: concrete, albedo: [0.16, 0.16, 0.17], grain: 0.25, grain_mm: 4.0,
     stains: 0.2, stain_mm: 500, pores: 0.0, lidar_reflectivity: 0.12, lidar_albedo: 1, concrete: false}
  - {name: steel, type: plain, albedo: [0.35, 0.36, 0.38], lidar_reflectivity: 0.5, lidar_albedo: 1, concrete: false}
  - {name: wood, type: concrete, albedo: [0.55, 0.40, 0.25], grain: 0.15, grain_mm: 6.0, stains: 0.1,
     stain_mm: 100, pores: 0.0, lidar_reflectivity: 0.4, lidar_albedo: 1, concrete: false}
  - {name: brick, type: concrete, albedo: [0.55, 0.28, 0.20], grain: 0.15, grain_mm: 8.0, stains: 0.2,
     stain_mm: 200, pores: 0.0, lidar_reflectivity: 0.3, lidar_albedo: 1, concrete: false}
  - {name: plastic, type: plain, albedo: [0.1, 0.25, 0.6], lidar_reflectivity: 0.25, lidar_albedo: 1, concrete: false}

primitives:
  - {name: slab, type: box, center: [0.0, 0.0, 0.56], size: [1.58, 0.30, 0.08], material: concrete, object: true}
  # Two steel trestles under the slab ends (the slab spans 1.30 m between them).
  - {name: support-a, type: box, center: [-0.65, 0.0, 0.26], size: [0.10, 0.40, 0.52], material: steel}
  - {name: support-b, type: box, center: [0.65, 0.0, 0.26], size: [0.10, 0.40, 0.52], material: steel}
  - {name: ground, type: plane, center: [0.0, 0.0, 0.0], size: [30.0, 30.0], material: asphalt}
  - {name: wall-north, type: box, center: [0.0, 4.0, 1.5], size: [12.0, 0.25, 3.0], material: brick}
  - {name: wall-west, type: box, center: [-5.0, 0.0, 1.5], size: [0.25, 8.0, 3.0], material: brick}
  - {name: column, type: cylinder, center: [3.0, 2.2, 1.5], radius: 0.25, height: 3.0, material: old-concrete}
  - {name: crate, type: box, center: [2.2, -1.8, 0.2], size: [0.6, 0.4, 0.4], material: wood, rotation_deg: [0, 0, 25]}
  - {name: bin, type: cylinder, center: [-2.4, -1.6, 0.35], radius: 0.25, height: 0.7, material: plastic}
  - {name: kerb, type: box, center: [0.0, -3.0, 0.075], size: [10.0, 0.2, 0.15], material: old-concrete}

cracks:
  - name: C1
    host: slab
    points: [[-0.45, -0.15, 0.6], [-0.444, 0, 0.6], [-0.44, 0.15, 0.6], [-0.438, 0.15, 0.52], [-0.434, 0, 0.52], [-0.432, -0.15, 0.52], [-0.43, -0.15, 0.6]]
    width_mm: [0.25, 0.2, 0.35, 0.9, 1.2, 0.8, 0.3]
    depth_mm: [4, 3, 5, 15, 20, 15, 5]
    meander_mm: 2.5
    meander_wavelength_mm: 70
  - name: C2
    host: slab
    points: [[-0.12, -0.15, 0.6], [-0.1245, 0, 0.6], [-0.1275, 0.15, 0.6], [-0.129, 0.15, 0.52], [-0.132, 0, 0.52], [-0.1335, -0.15, 0.52], [-0.135, -0.15, 0.6]]
    width_mm: [0.3, 0.25, 0.45, 1.4, 1.8, 1.3, 0.4]
    depth_mm: [5, 4, 6, 20, 25, 20, 6]
    meander_mm: 3
    meander_wavelength_mm: 70
  - name: C3
    host: slab
    points: [[0.18, -0.15, 0.6], [0.1875, 0, 0.6], [0.1925, 0.15, 0.6], [0.195, 0.15, 0.52], [0.2, 0, 0.52], [0.2025, -0.15, 0.52], [0.205, -0.15, 0.6]]
    width_mm: [0.3, 0.3, 0.5, 1.2, 1.6, 1.1, 0.35]
    depth_mm: [5, 5, 6, 18, 22, 18, 5]
    meander_mm: 3
    meander_wavelength_mm: 70
  - name: C4
    host: slab
    points: [[0.47, -0.15, 0.6], [0.464, 0, 0.6], [0.46, 0.15, 0.6], [0.458, 0.15, 0.52], [0.454, 0, 0.52], [0.452, -0.15, 0.52], [0.45, -0.15, 0.6]]
    width_mm: [0.2, 0.2, 0.3, 0.7, 1, 0.6, 0.25]
    depth_mm: [3, 3, 4, 12, 15, 12, 4]
    meander_mm: 2
    meander_wavelength_mm: 70

  # Hairline cracks (0.08-0.15 mm): on the top face and one side, shorter, meandering.
  - {name: H1, host: slab, points: [[-0.30, -0.15, 0.60], [-0.29, -0.06, 0.60], [-0.27, 0.02, 0.60]],
     width_mm: [0.15, 0.12, 0.08], depth_mm: [1.5, 1.0, 0.5], meander_mm: 1.5, meander_wavelength_mm: 40}
  - {name: H2, host: slab, points: [[0.02, 0.15, 0.60], [0.03, 0.15, 0.56], [0.035, 0.15, 0.53]],
     width_mm: [0.1, 0.12, 0.15], depth_mm: 1.0, meander_mm: 1.0, meander_wavelength_mm: 30}
  - {name: H3, host: slab, points: [[0.32, -0.08, 0.60], [0.34, 0.0, 0.60], [0.35, 0.09, 0.60]],
     width_mm: [0.08, 0.12, 0.1], depth_mm: 0.8, meander_mm: 1.5, meander_wavelength_mm: 35}
  - {name: H4, host: slab, points: [[-0.60, -0.15, 0.59], [-0.55, -0.15, 0.575], [-0.50, -0.15, 0.57]],
     width_mm: 0.1, depth_mm: 0.8, meander_mm: 1.0, meander_wavelength_mm: 30}

distractors:
  # Yellow reflective markers beside the measured points (they disturb segmentation).
  - {name: M1, type: marker, host: slab, center: [-0.40, -0.05, 0.60], diameter_mm: 25}
  - {name: M2, type: marker, host: slab, center: [-0.08, 0.15, 0.57], diameter_mm: 25}
  - {name: M3, type: marker, host: slab, center: [0.22, 0.05, 0.60], diameter_mm: 25}
  - {name: M4, type: marker, host: slab, center: [0.51, -0.15, 0.565], diameter_mm: 25}
  # Inspector's pen lines (thin, dark blue) and a chalk-like grey line: not cracks.
  - {name: P1, type: pen, host: slab, points: [[-0.20, -0.12, 0.60], [-0.20, 0.12, 0.60]], width_mm: 0.7, color: [0.05, 0.08, 0.3]}
  - {name: P2, type: pen, host: slab, points: [[0.10, -0.15, 0.595], [0.14, -0.15, 0.585]], width_mm: 0.6, color: [0.05, 0.05, 0.08]}
  # A formwork joint along the +y side, and the straight groove of a saw cut on the top near one end.
  - {name: J1, type: joint, host: slab, points: [[-0.79, 0.15, 0.545], [0.79, 0.15, 0.545]], width_mm: 2.0, depth_mm: 1.0}
  - {name: J2, type: joint, host: slab, points: [[0.70, -0.15, 0.60], [0.70, 0.15, 0.60]], width_mm: 3.0, depth_mm: 3.0}
  # Shadow of a cable across the top face (soft, wide, not a crack), and one on the ground.
  - {name: S1, type: shadow, host: slab, points: [[-0.60, -0.15, 0.60], [-0.52, 0.15, 0.60]], width_mm: 12, darkening: 0.55}
  - {name: S2, type: shadow, host: ground, points: [[-1.0, 0.4, 0.0], [1.0, 0.5, 0.0]], width_mm: 40, darkening: 0.6}
