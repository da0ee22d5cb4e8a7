# An annotated `crackscan run --config` file: the keys most often changed, each at its default.
# Every section and key is optional; a key left out keeps its default. docs/options.md lists every
# key (or run `crackscan run --print-config`); an unknown key is an error naming the file and key.
#
#   crackscan run --recording rec.bag --calib calib.yaml --config pipeline.yaml --out run/

odometry:                   # LiDAR-inertial odometry (docs/odometry.md); `crackscan odometry --config` reads this section too
  blind_m: 0.5              # [m] LiDAR points closer than this are dropped (the rig, the operator)
  max_range_m: 15           # [m] and farther ones
  scan_voxel_m: 0.05        # [m] scan downsampling; about the ring spacing at the working range
  map_voxel_m: 0.05         # [m] map resolution
  estimate_extrinsic: false # estimate T_imu_lidar online (when the calibration is uncertain)
  keep_dense_points: true   # the dense map feeds cleaning; false only for a trajectory-only run

cleaning:                   # map cleaning: crop, thinning, SOR, MLS (docs/clean.md)
  crop: view                # view | path | box | none: which part of the map is kept
  view_max_depth_m: 1.5     # [m] crop view: points some camera saw within this depth
  crop_box: []              # [m] crop box: xmin ymin zmin xmax ymax zmax (world frame)
  pre_voxel_m: 0.003        # [m] thinning before SOR/MLS (bounds their time; 0 = off)
  sor_k: 60                 # statistical outlier removal neighbours (0 = off)
  mls: true                 # Moving Least Squares smoothing of the LiDAR noise
  mls_radius_m: 0.02        # [m] MLS radius

keyframes:                  # which images are segmented and fused
  min_translation_m: 0.1    # [m] a new keyframe after this much camera motion
  min_rotation_deg: 10      # [deg] or this much turning
  min_overlap: 0.7          # or when it shares less than this of the cloud with the last keyframe

segmentation:               # base crack masks (docs/segmentation.md)
  model: ""                 # TorchScript model ("" = models/crackseg-default.pt)
  masks_dir: ""             # use these crack maps (<stamp>.png) instead of the model (also --masks)
  downscale: 0              # run the network at 1/downscale resolution (0 = automatic, about 2048 px wide)
  threshold: -1             # crack probability threshold (< 0: the model's own)
  shape_filter: false       # remove straight joints / saw cuts and pores from the masks
  threads: 2                # LibTorch CPU threads

refinement:                 # prompt-based refinement of the masks (docs/refinement.md)
  method: classic           # none | classic (no weights) | sam (needs sam_checkpoint)
  sam_checkpoint: ""        # SAM / MobileSAM checkpoint (method sam; also --sam-checkpoint)
  sam_model: vit_b          # vit_b | vit_l | vit_h | vit_t (MobileSAM)
  ridge_tracking: true      # extend the masks along the thin crack tails

fusion:                     # colour and crack labels onto the cloud (docs/fusion.md)
  max_depth_m: 10           # [m] views farther from a point are not used
  visibility: zbuffer       # zbuffer | hpr
  ideal_distance_m: 0.5     # [m] preferred camera distance (best resolution of the rig)
  top_views: 5              # views kept per point
  label_threshold: 0.5      # a point is crack when its fused probability reaches this

measurement:                # 3D crack width per view and station (docs/measurement.md)
  spacing_mm: 10            # [mm] station spacing along each crack
  method: profile           # profile (sub-pixel grey-level profile) | mask (mask edges)
  profile_crack_reflectance: 0.2  # crack interior / background brightness (real gauge profiles: 0.1)
  plane_radius_mm: 25       # [mm] cloud points for the local plane at a station
  max_footprint_mm_per_px: 0.5  # [mm/px] coarser views do not measure
  max_view_angle_deg: 75    # [deg] more oblique views do not measure

inventory:                  # 3D crack instances
  link_distance_mm: 3       # [mm] pieces of different views this close are one crack
  gap_distance_mm: 12       # [mm] piece ends this close are joined too
  min_length_mm: 15         # [mm] shorter cracks are dropped
  min_views: 1              # cracks seen in fewer views are dropped

report:                     # report.html
  overview_px: 640          # [px] long side of the overview renderings
  crops_per_crack: 3        # image crops shown per crack
  gt_align: se3             # with --gt: run frame to ground truth by se3 (trajectory fit) | first (first pose)
