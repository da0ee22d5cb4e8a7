# measure: crack width measurement (grey-level profile estimator; 3D stations come later).
crackscan_add_library(crackscan_measure SOURCES width_profile.cc DEPS crackscan_core)
crackscan_add_test(measure_test SOURCES width_profile_test.cc DEPS crackscan_measure)
