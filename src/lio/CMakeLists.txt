# lio: LiDAR-inertial odometry (iterated error-state Kalman filter, FAST-LIO2 method, clean-room).
find_package(TBB REQUIRED)
crackscan_add_library(crackscan_lio
  SOURCES options.cc voxel_map.cc plane.cc state.cc smoother.cc odometry.cc trajectory_eval.cc outputs.cc trajectory_map.cc gt_frame.cc recording_odometry.cc visual_aid.cc
  DEPS crackscan_core crackscan_io TBB::tbb opencv_core opencv_imgproc opencv_video opencv_calib3d nlohmann_json::nlohmann_json)
# Test support: an analytic room scene and rig (independent of src/sim).
crackscan_add_library(crackscan_lio_synthetic SOURCES synthetic.cc DEPS crackscan_lio crackscan_sim)
crackscan_add_test(lio_test
  SOURCES voxel_map_test.cc plane_test.cc state_test.cc smoother_test.cc trajectory_eval_test.cc odometry_test.cc outputs_test.cc trajectory_map_test.cc gt_frame_test.cc options_test.cc visual_aid_test.cc
  DEPS crackscan_lio crackscan_lio_synthetic)
# End-to-end on the project simulator; only while the simulator's motion part is in the tree.
if(TARGET crackscan_sim AND EXISTS ${PROJECT_SOURCE_DIR}/src/sim/lidar_sim.cc)
  # Test support: hard scenes (pier, wall, tunnel, ...) on the simulator, run and measured.
  crackscan_add_library(crackscan_lio_simcases SOURCES sim_scenes.cc DEPS crackscan_lio crackscan_sim)
  crackscan_add_test(lio_sim_test SOURCES sim_odometry_test.cc sim_hard_cases_test.cc DEPS crackscan_lio crackscan_sim crackscan_lio_simcases)
endif()
