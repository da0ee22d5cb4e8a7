# measure: crack width measurement (grey-level profile estimator), 3D stations along cracks,
# multi-view combination, crack inventory and evaluation against the simulator's ground truth,
# faces of the member and crack maps per face (SVG, DXF via Debian libdxflib, JSON index).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CRACKSCAN_DXFLIB REQUIRED IMPORTED_TARGET GLOBAL dxflib)
crackscan_add_library(crackscan_measure
  SOURCES width_profile.cc geometry.cc skeleton.cc stations.cc inventory.cc inventory_io.cc evaluate.cc measure3d.cc
          faces.cc dxf.cc crack_map.cc crack_map_eval.cc
  DEPS crackscan_core crackscan_io crackscan_fusion crackscan_refine opencv_core opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json fmt::fmt)
# dxflib stays private: no dxflib header is reachable from a public measure header.
target_link_libraries(crackscan_measure PRIVATE PkgConfig::CRACKSCAN_DXFLIB)
crackscan_add_test(measure_test
  SOURCES width_profile_test.cc stations_test.cc inventory_test.cc evaluate_test.cc crack_map_test.cc dxf_test.cc
  DEPS crackscan_measure)
