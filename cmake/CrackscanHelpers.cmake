# Shared helpers so every stage library gets the same standard and warnings.
function(crackscan_set_warnings target)
  target_compile_features(${target} PUBLIC cxx_std_17)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
endfunction()

# crackscan_add_library(NAME SOURCES ... DEPS ...)
function(crackscan_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  crackscan_set_warnings(${name})
endfunction()

# crackscan_add_test(NAME SOURCES ... DEPS ...): one GoogleTest binary per module,
# registered as ctest tests whose names start with the module, so `ctest -R sim` runs one module.
function(crackscan_add_test name)
  if(NOT CRACKSCAN_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest_main)
  crackscan_set_warnings(${name})
  include(GoogleTest)
  # Tests find the sources and ../shared through compile definitions (env overrides in the tests).
  target_compile_definitions(${name} PRIVATE
    CRACKSCAN_TEST_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CRACKSCAN_TEST_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  gtest_discover_tests(${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 120)
endfunction()
