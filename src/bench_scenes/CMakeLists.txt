# bench_scenes: `crackscan bench scenes` (docs/benchmark.md): simulate a family of scenes, run the
# pipeline on each as a child process, collect and aggregate the figures, bench.json/csv/html.
find_package(Threads REQUIRED)
crackscan_add_library(crackscan_bench_scenes
  SOURCES scenes.cc collect.cc aggregate.cc outputs.cc runner.cc pipeline_bench.cc
  DEPS crackscan_core crackscan_io crackscan_sim crackscan_lio crackscan_measure crackscan_pipeline
       opencv_core opencv_imgproc opencv_imgcodecs yaml-cpp fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
crackscan_add_test(bench_scenes_test SOURCES bench_scenes_test.cc DEPS crackscan_bench_scenes)
