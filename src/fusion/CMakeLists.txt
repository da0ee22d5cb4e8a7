# fusion: multi-view projection of colours and crack labels onto the cloud (docs/fusion.md).
# Hidden Point Removal needs a 3D convex hull: qhull's reentrant C API (Debian libqhull-dev).
find_path(CRACKSCAN_QHULL_INCLUDE_DIR libqhull_r/libqhull_r.h REQUIRED)
find_library(CRACKSCAN_QHULL_R_LIBRARY qhull_r REQUIRED)
add_library(crackscan_qhull INTERFACE)
target_include_directories(crackscan_qhull SYSTEM INTERFACE ${CRACKSCAN_QHULL_INCLUDE_DIR})
target_link_libraries(crackscan_qhull INTERFACE ${CRACKSCAN_QHULL_R_LIBRARY})

crackscan_add_library(crackscan_fusion
  SOURCES options.cc visibility.cc normals.cc fusion.cc poses.cc driver.cc semantic_eval.cc projection_check.cc
  DEPS crackscan_core crackscan_io opencv_core opencv_imgproc opencv_imgcodecs TBB::tbb nlohmann_json::nlohmann_json)
target_link_libraries(crackscan_fusion PRIVATE crackscan_qhull)

crackscan_add_test(fusion_test
  SOURCES fusion_test.cc visibility_test.cc eval_test.cc projection_check_test.cc
  DEPS crackscan_fusion crackscan_sim opencv_imgcodecs)
