# The paper's handheld rig (docs/scene-format.md, section "rig"). Every key is optional; missing
# keys keep the built-in defaults, which are these values.
calibration: reference        # "reference" = referenceRigCalibration(), or a crackscan calibration YAML path
# Camera: HikRobot MV-CH120-10GC, 4096 x 3000 global shutter, 16 mm lens, about 5 Hz.
camera_rate_hz: 5.0
exposure_time_s: 0.002        # [s]
exposure_noise_sigma: 0.01    # [0-1 grey] per pixel
defocus_sigma_px: 0.0         # [px] Gaussian blur, 0 = off
motion_blur: 0.0              # 0 = off, 1 = smear over the exposure time
supersampling: 4              # rays per pixel side near cracks/edges (4 -> 16 rays/px)
adaptive_supersampling: true  # 1 ray/px where nothing thinner than the grain is near
image_scale: 1.0              # render at this fraction of 4096 x 3000
# LiDAR: Hesai XT32M2X, 32 channels, 360 x 40.3 deg, 0.18 x 1.3 deg, 0.5 cm (1 sigma), 10 Hz.
lidar_channels: 32
lidar_vertical_fov_deg: 40.3
lidar_vertical_step_deg: 1.3
lidar_horizontal_step_deg: 0.18
lidar_rate_hz: 10.0
lidar_range_noise_m: 0.005
lidar_min_range_m: 0.5
lidar_max_range_m: 300.0
# IMU: WitMotion HWT905 at 200 Hz (low-cost MEMS noise figures).
imu_rate_hz: 200.0
gyro_noise_density: 1.7e-4     # [rad/s/sqrt(Hz)]
acc_noise_density: 2.0e-3      # [m/s^2/sqrt(Hz)]
gyro_bias_random_walk: 2.0e-5  # [rad/s^2/sqrt(Hz)]
acc_bias_random_walk: 3.0e-4   # [m/s^3/sqrt(Hz)]
noise_free: false
