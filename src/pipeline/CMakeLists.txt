# pipeline: `crackscan run` end to end (docs/pipeline.md): stage wiring, one YAML of options,
# stage folders + manifest for --from, report.html. Segmentation needs LibTorch (crackscan_seg).
# One file per stage in stages/ (picked up here), one row per stage in stage_table.cc.
file(GLOB CRACKSCAN_PIPELINE_STAGES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/stages/*.cc)
crackscan_add_library(crackscan_pipeline
  SOURCES options.cc stage_table.cc stage_context.cc stages.cc report.cc run_summary.cc pipeline.cc ${CRACKSCAN_PIPELINE_STAGES}
  DEPS crackscan_core crackscan_io crackscan_sim crackscan_lio crackscan_cloud crackscan_fusion crackscan_refine
       crackscan_measure opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp spdlog::spdlog fmt::fmt
       nlohmann_json::nlohmann_json)
if(TARGET crackscan_seg)
  target_link_libraries(crackscan_pipeline PUBLIC crackscan_seg)
  target_compile_definitions(crackscan_pipeline PRIVATE CRACKSCAN_PIPELINE_WITH_TORCH
    CRACKSCAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
else()
  target_compile_definitions(crackscan_pipeline PRIVATE CRACKSCAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
if(TARGET crackscan_sam)
  target_link_libraries(crackscan_pipeline PUBLIC crackscan_sam)
  target_compile_definitions(crackscan_pipeline PRIVATE CRACKSCAN_PIPELINE_WITH_SAM)
endif()
crackscan_add_test(pipeline_test
  SOURCES options_test.cc stages_test.cc report_test.cc odometry_stage_test.cc
  DEPS crackscan_pipeline crackscan_lio_synthetic)
