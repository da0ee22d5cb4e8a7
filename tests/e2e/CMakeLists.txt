# End-to-end test: `crackscan demo` (the simulated demo scene through `crackscan run --gt`) with
# thresholds on the ground-truth figures. Label e2e: `ctest -L e2e` runs it alone, `-LE e2e` skips it.
add_executable(e2e_demo_test demo_test.cc)
target_link_libraries(e2e_demo_test PRIVATE crackscan_io crackscan_lio nlohmann_json::nlohmann_json GTest::gtest)
crackscan_set_warnings(e2e_demo_test)
# The test runs the built binary (override: e2e_demo_test --crackscan PATH); the model comes from
# the source tree.
target_compile_definitions(e2e_demo_test PRIVATE
  CRACKSCAN_E2E_BINARY="$<TARGET_FILE:crackscan>"
  CRACKSCAN_E2E_OUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/demo")
add_dependencies(e2e_demo_test crackscan)
add_test(NAME e2e_demo COMMAND e2e_demo_test WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
# About 25 s on 2 idle cores; the timeout leaves room for a loaded CI machine.
set_tests_properties(e2e_demo PROPERTIES LABELS e2e TIMEOUT 300
  ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;CRACKSCAN_MODEL=${PROJECT_SOURCE_DIR}/models/crackseg-default.pt")
