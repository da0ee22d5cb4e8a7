camera:
  resolution: [640, 480]
  intrinsics: [500, 500, 320, 240]
  distortion_model: equidistant
  distortion: [0.1, -0.01, 0.001, 0.0001]
T_lidar_camera:
  rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
  translation: [0.1, 0, -0.05]
T_imu_lidar: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
camera_time_offset: -0.004
imu_acc_in_g: true
