# cloud: map cleaning (crop, SOR, MLS, voxel thinning, normals) and cloud metrics on top of PCL.
find_package(PCL 1.10 REQUIRED COMPONENTS common filters kdtree search features surface)
crackscan_add_library(crackscan_cloud SOURCES clean.cc crop.cc mls.cc voxel.cc cloud_eval.cc DEPS crackscan_core crackscan_io nlohmann_json::nlohmann_json TBB::tbb)
target_include_directories(crackscan_cloud SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(crackscan_cloud PRIVATE ${PCL_LIBRARIES})
target_compile_definitions(crackscan_cloud PRIVATE ${PCL_DEFINITIONS})
crackscan_add_test(cloud_test SOURCES clean_test.cc crop_test.cc mls_test.cc voxel_test.cc cloud_eval_test.cc DEPS crackscan_cloud TBB::tbb)
target_include_directories(cloud_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(cloud_test PRIVATE ${PCL_LIBRARIES})
