add_executable(crackscan main.cc cmd_simulate.cc cmd_scene.cc cmd_inspect.cc cmd_convert.cc cmd_calib.cc cmd_odometry.cc cmd_measure.cc cmd_measure3d.cc cmd_fuse.cc cmd_eval_semantic.cc cmd_eval_projection.cc cmd_clean.cc cmd_eval_cloud.cc cmd_eval_trajectory.cc cmd_eval_crackmap.cc cmd_calib_lidar_camera.cc cmd_calib_intrinsics.cc cmd_run.cc cmd_bench.cc cmd_campaign.cc cmd_compare.cc topic_args.cc trajectory_args.cc lidar_camera_args.cc
  "$<$<BOOL:${CRACKSCAN_WITH_TORCH}>:cmd_segment.cc;cmd_segment_predict.cc;cmd_segment_eval.cc;segment_args.cc>"
  "$<$<AND:$<BOOL:${CRACKSCAN_WITH_TORCH}>,$<TARGET_EXISTS:crackscan_sam>>:cmd_sam.cc;cmd_sam_random.cc;sam_args.cc>")
target_link_libraries(crackscan PRIVATE crackscan_core crackscan_io crackscan_sim crackscan_lio crackscan_measure crackscan_fusion crackscan_cloud crackscan_calib crackscan_pipeline crackscan_bench_scenes crackscan_campaign crackscan_monitor
  "$<$<BOOL:${CRACKSCAN_WITH_TORCH}>:crackscan_seg;crackscan_seg_eval>" crackscan_refine
  $<$<AND:$<BOOL:${CRACKSCAN_WITH_TORCH}>,$<TARGET_EXISTS:crackscan_sam>>:crackscan_sam>
  CLI11::CLI11 spdlog::spdlog fmt::fmt nlohmann_json::nlohmann_json)
if(CRACKSCAN_WITH_TORCH)
  target_compile_definitions(crackscan PRIVATE CRACKSCAN_WITH_TORCH CRACKSCAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    $<$<TARGET_EXISTS:crackscan_sam>:CRACKSCAN_WITH_SAM>)
endif()
crackscan_set_warnings(crackscan)
