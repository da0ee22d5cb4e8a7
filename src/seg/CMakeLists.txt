# seg: DeepLabv3+ crack segmentation (LibTorch, CPU).
# Global so the torch targets propagate to targets that link crackscan_seg elsewhere.
set(CMAKE_FIND_PACKAGE_TARGETS_GLOBAL ON)
find_package(Torch REQUIRED)
set(CMAKE_FIND_PACKAGE_TARGETS_GLOBAL OFF)
crackscan_add_library(crackscan_seg
  SOURCES model.cc dataset.cc metrics.cc model_io.cc infer.cc train.cc shape_filter.cc
  DEPS crackscan_core ${TORCH_LIBRARIES} opencv_core opencv_imgproc opencv_imgcodecs opencv_ximgproc
       nlohmann_json::nlohmann_json)
crackscan_add_test(seg_test
  SOURCES seg_test.cc
  DEPS crackscan_seg)
if(CRACKSCAN_BUILD_BENCHMARKS)
  add_executable(segment_bench segment_bench.cc)
  target_link_libraries(segment_bench PRIVATE crackscan_seg)
  crackscan_set_warnings(segment_bench)
endif()
crackscan_add_test(shape_filter_test
  SOURCES shape_filter_test.cc
  DEPS crackscan_seg)
