crackscan_add_library(crackscan_core
  SOURCES time.cc pose.cc camera.cc calibration.cc atomic_file.cc progress.cc pose_json.cc output_frame.cc json_file.cc profile.cc grey.cc
  DEPS Eigen3::Eigen opencv_core opencv_imgproc yaml-cpp nlohmann_json::nlohmann_json)
crackscan_add_test(core_test
  SOURCES pose_test.cc pose_json_test.cc voxel_key_test.cc srgb_test.cc camera_test.cc calibration_test.cc options_yaml_test.cc output_frame_test.cc json_file_test.cc profile_test.cc grey_test.cc
  DEPS crackscan_core)
