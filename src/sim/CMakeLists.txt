# sim: handheld-rig simulator with ground truth (scene/camera part + motion part).
set(CRACKSCAN_SIM_SOURCES scene_spec.cc scene.cc render.cc ground_truth.cc simulator.cc scene_writer.cc
  random_scene.cc raycast_view.cc epoch.cc)
foreach(f trajectory.cc imu_sim.cc lidar_sim.cc paths.cc)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
    list(APPEND CRACKSCAN_SIM_SOURCES ${f})
  endif()
endforeach()
crackscan_add_library(crackscan_sim SOURCES ${CRACKSCAN_SIM_SOURCES}
  DEPS crackscan_core crackscan_io opencv_imgproc opencv_imgcodecs TBB::tbb nlohmann_json::nlohmann_json)
# Presets: the source tree's configs/ and the installed copy; $CRACKSCAN_CONFIG_DIR overrides both.
target_compile_definitions(crackscan_sim PRIVATE
  CRACKSCAN_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs"
  CRACKSCAN_INSTALL_CONFIG_DIR="${CMAKE_INSTALL_PREFIX}/share/crackscan/configs")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/ DESTINATION share/crackscan/configs)

crackscan_add_test(sim_test SOURCES scene_test.cc render_test.cc raycast_view_test.cc DEPS crackscan_sim)
# random inspection scenes (generator, YAML writer, golden family scenes)
crackscan_add_test(random_scene_test SOURCES random_scene_test.cc DEPS crackscan_sim)
# epochs: later inspections of the same scene (growth, new cracks, change truth)
crackscan_add_test(epoch_test SOURCES epoch_test.cc DEPS crackscan_sim)

# motion part (trajectory, IMU, LiDAR): tests
crackscan_add_test(motion_test SOURCES motion_test.cc DEPS crackscan_sim TBB::tbb)
crackscan_add_test(paths_test SOURCES paths_test.cc DEPS crackscan_sim)
