# fuzz: libFuzzer targets for the readers of outside data, with ASan + UBSan (docs/fuzzing.md).
# Configured by -DCRACKSCAN_FUZZ=ON with clang; scripts/fuzz.sh configures build-fuzz/ (no
# LibTorch) and, for the LibTorch readers, build-fuzz-torch/ (-DCRACKSCAN_WITH_TORCH=ON), builds,
# makes the corpora and runs each target. Only the libraries the targets link are built.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "CRACKSCAN_FUZZ needs clang for libFuzzer: configure with "
    "-DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ (Debian package clang)")
endif()

# Abort on the first UB report so libFuzzer keeps the input as a crash artifact.
set(CRACKSCAN_FUZZ_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=all
  -fno-omit-frame-pointer)

# Our libraries get the sanitizers and libFuzzer's coverage instrumentation too, so that a bug
# inside a reader is caught where it happens and the fuzzer sees the readers' branches. LibTorch
# itself is not instrumented.
foreach(lib crackscan_core crackscan_io crackscan_sim crackscan_lio crackscan_cloud crackscan_fusion
            crackscan_calib crackscan_refine crackscan_measure crackscan_monitor crackscan_seg
            crackscan_seg_eval crackscan_sam crackscan_pipeline)
  if(TARGET ${lib})
    target_compile_options(${lib} PRIVATE ${CRACKSCAN_FUZZ_SANITIZERS} -fsanitize=fuzzer-no-link)
  endif()
endforeach()

# crackscan_add_fuzzer(NAME SOURCES ... DEPS ...): one libFuzzer binary per reader.
function(crackscan_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_compile_options(${name} PRIVATE ${CRACKSCAN_FUZZ_SANITIZERS} -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE ${CRACKSCAN_FUZZ_SANITIZERS} -fsanitize=fuzzer)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  crackscan_set_warnings(${name})
  set_property(GLOBAL APPEND PROPERTY CRACKSCAN_FUZZERS ${name})
endfunction()

crackscan_add_fuzzer(pcd_fuzz SOURCES pcd_fuzz.cc DEPS crackscan_io)
crackscan_add_fuzzer(ply_fuzz SOURCES ply_fuzz.cc DEPS crackscan_io)
crackscan_add_fuzzer(tum_fuzz SOURCES tum_fuzz.cc DEPS crackscan_io)
crackscan_add_fuzzer(imu_csv_fuzz SOURCES imu_csv_fuzz.cc DEPS crackscan_io)
crackscan_add_fuzzer(bag_fuzz SOURCES bag_fuzz.cc DEPS crackscan_io)
crackscan_add_fuzzer(las_fuzz SOURCES las_fuzz.cc DEPS crackscan_io)
crackscan_add_fuzzer(calibration_fuzz SOURCES calibration_fuzz.cc DEPS crackscan_core)
crackscan_add_fuzzer(kalibr_fuzz SOURCES kalibr_fuzz.cc DEPS crackscan_core)
crackscan_add_fuzzer(scene_fuzz SOURCES scene_fuzz.cc DEPS crackscan_sim)
# The pipeline options need crackscan_pipeline, i.e. every stage library (PCL included): built
# only on request (ninja options_fuzz), scripts/fuzz.sh runs it when named.
crackscan_add_fuzzer(options_fuzz SOURCES options_fuzz.cc DEPS crackscan_pipeline)
set_target_properties(options_fuzz PROPERTIES EXCLUDE_FROM_ALL ON)

# Helpers for the corpora: write small valid files with crackscan's own writers.
function(crackscan_add_seed_maker name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_compile_options(${name} PRIVATE ${CRACKSCAN_FUZZ_SANITIZERS})
  target_link_options(${name} PRIVATE ${CRACKSCAN_FUZZ_SANITIZERS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  crackscan_set_warnings(${name})
endfunction()
crackscan_add_seed_maker(fuzz_make_seeds SOURCES make_seeds.cc DEPS crackscan_io)

# The LibTorch readers (-DCRACKSCAN_WITH_TORCH=ON, build-fuzz-torch/ in scripts/fuzz.sh).
if(TARGET crackscan_sam AND TARGET crackscan_seg)
  crackscan_add_fuzzer(checkpoint_fuzz SOURCES checkpoint_fuzz.cc DEPS crackscan_sam)
  crackscan_add_fuzzer(pickle_fuzz SOURCES pickle_fuzz.cc DEPS crackscan_sam)
  crackscan_add_fuzzer(model_json_fuzz SOURCES model_json_fuzz.cc DEPS crackscan_seg)
  crackscan_add_seed_maker(fuzz_make_torch_seeds SOURCES make_torch_seeds.cc DEPS crackscan_sam crackscan_seg)
endif()
