#pragma once
// The scenes of `crackscan bench scenes` (docs/benchmark.md): random scenes by seed (the family of
// sim/random_scene.h, simulated by a child `crackscan simulate --random SEED`), presets and scene
// files, and the seed split: seeds 0-999 train and tune, seeds from 1000 on only evaluate.
#include <cstdint>
#include <string>
#include <vector>

#include "core/seed_split.h"

namespace crackscan::bench {

/// Seed list: comma-separated seeds and inclusive ranges, "1000-1019", "5", "1,3,7-9". Sorted,
/// duplicates removed. Throws std::invalid_argument quoting the bad item ("9-7": range runs
/// backwards; "x": not a number; "": empty list).
std::vector<std::uint64_t> parseSeedList(const std::string& text);

enum class SceneSource { kRandom, kPreset, kFile };
const char* toString(SceneSource s);

struct BenchScene {
  std::string id;            ///< folder under DIR/scenes: the seed, or "<preset>" / "<file stem>"
  SceneSource source = SceneSource::kRandom;
  std::uint64_t seed = 0;    ///< random: the scene seed; preset / file: the sensor-noise seed
  std::string preset, file;  ///< preset name / scene YAML path
  bool evaluation() const { return source == SceneSource::kRandom && isEvaluationSeed(seed); }
  /// "training" (seed < 1000), "evaluation" (seed >= 1000) or "preset" (not of the random family).
  std::string split() const;
};

/// Random scenes for the seeds, then the presets and scene files (noise seed `noise_seed`). Throws
/// std::invalid_argument when two scenes would share a folder.
std::vector<BenchScene> makeScenes(const std::vector<std::uint64_t>& seeds, const std::vector<std::string>& presets,
                                   const std::vector<std::string>& files, std::uint64_t noise_seed = 1);

}  // namespace crackscan::bench
