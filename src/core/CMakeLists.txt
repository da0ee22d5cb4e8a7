crackscan_add_library(crackscan_core
  SOURCES time.cc pose.cc camera.cc calibration.cc atomic_file.cc progress.cc
  DEPS Eigen3::Eigen opencv_core yaml-cpp)
crackscan_add_test(core_test
  SOURCES pose_test.cc camera_test.cc calibration_test.cc
  DEPS crackscan_core)
