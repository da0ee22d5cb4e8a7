#pragma once
// `crackscan bench scenes`: every scene is simulated and run through the pipeline by CHILD
// processes of the crackscan binary (a crash or exit in one scene cannot end the bench), N scenes
// at a time, each child's output captured in DIR/scenes/<id>/log.txt.
#include <functional>
#include <string>
#include <vector>

#include "bench_scenes/results.h"
#include "bench_scenes/scenes.h"

namespace crackscan::bench {

struct BenchOptions {
  std::string out_dir;            ///< DIR: scenes/<id>/{sim,run,log.txt}, bench.json/csv/html
  std::string exe;                ///< crackscan binary the children run (the CLI passes /proc/self/exe)
  int jobs = 1;                   ///< scenes at once
  bool full = false;              ///< random scenes at full size (`simulate --random --full`), else reduced
  /// Steps to do: "simulate" (skipped when cached), "run", "collect". A scene without the earlier
  /// steps' outputs fails in the first missing one.
  std::vector<std::string> steps = {"simulate", "run", "collect"};
  std::string config;             ///< pipeline options YAML for every run ("" = the defaults)
  bool resimulate = false;        ///< ignore the simulation cache
  std::string log_level = "info"; ///< the children's --log-level
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// Called (serialised) as each scene finishes: its result, how many are done, of how many.
using SceneDoneFn = std::function<void(const SceneResult&, std::size_t done, std::size_t total)>;

/// The command lines of a scene's children (argv without the program), for logs and tests.
std::vector<std::string> simulateArgs(const BenchScene& scene, const std::string& sim_dir, const BenchOptions& o);
std::vector<std::string> runArgs(const std::string& sim_dir, const std::string& run_dir, const std::string& config,
                                 const BenchOptions& o);

/// What a cached simulation must match: the simulate arguments and, for scene files and presets,
/// the scene YAML text (a random scene's YAML, from a child `crackscan scene random`, is added by
/// the runner). Throws naming a scene file that cannot be read.
std::string sceneKey(const BenchScene& scene, const BenchOptions& o);

struct BenchRun {
  std::vector<SceneResult> scenes;    ///< in the order given
  std::vector<Aggregate> aggregates;  ///< aggregateBench
  std::vector<std::string> outputs;   ///< bench.json, bench.csv, bench.html
};

/// Runs every scene, aggregates, writes bench.json/csv/html into DIR. Throws only for bad options
/// or an unwritable DIR; a scene's failure is recorded in its result.
BenchRun runBench(const std::vector<BenchScene>& scenes, const BenchOptions& options, const SceneDoneFn& on_done = {});

}  // namespace crackscan::bench
