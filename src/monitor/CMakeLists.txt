# monitor: two inspections of the same member compared: registration of B onto A (PCL FPFH +
# RANSAC, GICP), crack matching (splits, merges, new, vanished), growth with uncertainty,
# changes.json / .csv / compare.html, and the evaluation against the simulator's change truth.
find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree search features registration)
crackscan_add_library(crackscan_monitor
  SOURCES registration.cc matching.cc growth.cc compare.cc compare_html.cc compare_eval.cc
  DEPS crackscan_core crackscan_io crackscan_lio crackscan_measure nlohmann_json::nlohmann_json)
target_include_directories(crackscan_monitor SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(crackscan_monitor PRIVATE ${PCL_LIBRARIES})
target_compile_definitions(crackscan_monitor PRIVATE ${PCL_DEFINITIONS})
crackscan_add_test(monitor_test SOURCES registration_test.cc matching_test.cc growth_test.cc compare_test.cc DEPS crackscan_monitor)
