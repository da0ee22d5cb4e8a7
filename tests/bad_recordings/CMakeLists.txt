# Bad-recording catalogue (docs/results/reliability.md): one small simulated recording, each bad
# case derived from it, `crackscan inspect` and `crackscan run` on each, outcome checked.
# Label bad_recordings (`ctest -L bad_recordings`); about a minute on 2 cores.
add_executable(bad_recording_make make_bad_recording.cc)
target_link_libraries(bad_recording_make PRIVATE crackscan_io)
crackscan_set_warnings(bad_recording_make)
add_test(NAME bad_recordings
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_catalogue.sh $<TARGET_FILE:crackscan>
          $<TARGET_FILE:bad_recording_make> ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(bad_recordings PROPERTIES LABELS bad_recordings TIMEOUT 600 SKIP_RETURN_CODE 77
  ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;CRACKSCAN_MODEL=${PROJECT_SOURCE_DIR}/models/crackseg-default.pt")
add_test(NAME bad_recordings_disk_full
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/disk_full.sh $<TARGET_FILE:crackscan>
          $<TARGET_FILE:bad_recording_make> ${CMAKE_CURRENT_BINARY_DIR}/work-disk-full)
set_tests_properties(bad_recordings_disk_full PROPERTIES LABELS bad_recordings TIMEOUT 300 SKIP_RETURN_CODE 77
  ENVIRONMENT "OMP_WAIT_POLICY=PASSIVE;CRACKSCAN_MODEL=${PROJECT_SOURCE_DIR}/models/crackseg-default.pt")
