# calib: camera intrinsics, targetless camera-LiDAR extrinsic refinement (NID, Nelder-Mead).
# aruco (contrib) for ChArUco boards; the top-level find_package lists only the core modules.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d aruco)
crackscan_add_library(crackscan_calib
  SOURCES nelder_mead.cc nid.cc observability.cc lidar_camera.cc lidar_map.cc pjlab.cc intrinsics.cc refine_trials.cc report_io.cc
  DEPS crackscan_core crackscan_io opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_aruco
       nlohmann_json::nlohmann_json)

crackscan_add_test(calib_test
  SOURCES nid_test.cc nelder_mead_test.cc observability_test.cc lidar_camera_test.cc intrinsics_test.cc refine_trials_test.cc
  DEPS crackscan_calib crackscan_sim)
if(TARGET calib_test)
  # The real-data reader test finds /work/shared-style data beside the source tree.
  target_compile_definitions(calib_test PRIVATE CALIB_TEST_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
endif()
