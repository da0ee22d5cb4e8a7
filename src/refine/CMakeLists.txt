# refine: crack-aware prompts, quality assessment with fallback, the weight-free classic refiner
# (OpenCV only; SAM lives in src/sam behind the PromptSegmenter interface).
crackscan_add_library(crackscan_refine
  SOURCES mask_ops.cc prompts.cc quality.cc refine.cc classic_segmenter.cc ridge_tracking.cc
  DEPS crackscan_core opencv_core opencv_imgproc nlohmann_json::nlohmann_json)
crackscan_add_test(refine_test SOURCES refine_test.cc DEPS crackscan_refine)
crackscan_add_test(ridge_tracking_test SOURCES ridge_tracking_test.cc DEPS crackscan_refine)
