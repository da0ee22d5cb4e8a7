# Benchmark and evaluation programs: not part of the pipeline, each prints figures and lists its
# arguments with --help. Built with CRACKSCAN_BUILD_BENCHMARKS; build/bench/<library>/<program>.
# (bench/peers and bench/tools hold scripts, not programs.)

# crackscan_add_bench(NAME FOLDER DEPS ...): FOLDER/NAME.cc -> build/bench/FOLDER/NAME
function(crackscan_add_bench name folder)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(${name} ${folder}/${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} CLI11::CLI11)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/${folder})
  crackscan_set_warnings(${name})
endfunction()

# calib: intrinsics on rendered boards, LiDAR-camera refinement on PJLab samples and simulated recordings.
crackscan_add_bench(calib_eval calib DEPS crackscan_calib crackscan_io crackscan_sim fmt::fmt)
# lio: the analytic room (lio/synthetic.h) and the hard simulated scenes (lio/sim_scenes.h).
crackscan_add_bench(lio_bench lio DEPS crackscan_lio crackscan_lio_synthetic)
if(TARGET crackscan_lio_simcases)
  crackscan_add_bench(lio_scene_bench lio DEPS crackscan_lio_simcases)
endif()
# fusion: visibility tests per second; evaluation clouds on the simulator's true surfaces / LiDAR with GT poses.
crackscan_add_bench(fusion_bench fusion DEPS crackscan_fusion crackscan_sim)
crackscan_add_bench(fusion_gt_cloud fusion DEPS crackscan_fusion nlohmann_json::nlohmann_json)
# refine: ridge tracking time per keyframe.
crackscan_add_bench(ridge_bench refine DEPS crackscan_refine opencv_imgcodecs)
# sim: renderer rays/s, demo and walkway-slab seconds, bag MB per minute; LiDAR sweep time.
crackscan_add_bench(simulate_bench sim DEPS crackscan_sim TBB::tbb)
if(EXISTS ${PROJECT_SOURCE_DIR}/src/sim/lidar_sim.cc)
  crackscan_add_bench(lidar_bench sim DEPS crackscan_sim TBB::tbb)
endif()
# seg, sam (LibTorch): prediction MP/s, SAM encoder time.
if(TARGET crackscan_seg)
  crackscan_add_bench(segment_bench seg DEPS crackscan_seg)
endif()
if(TARGET crackscan_sam)
  crackscan_add_bench(sam_bench sam DEPS crackscan_sam)
endif()
