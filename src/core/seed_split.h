#pragma once
// The split of the random-scene seeds (`crackscan simulate --random`, `crackscan bench scenes`),
// fixed once for the project: seeds below kFirstEvaluationSeed may be used to train models and to
// choose defaults and thresholds; seeds from it on are for evaluation only.
#include <cstdint>

namespace crackscan {

constexpr std::uint64_t kFirstEvaluationSeed = 1000;
inline bool isEvaluationSeed(std::uint64_t seed) { return seed >= kFirstEvaluationSeed; }
/// The rule as written into model JSON files and benchmark outputs.
constexpr const char* kSeedSplitRule =
    "random-scene seeds 0-999: training and tuning; 1000 and above: evaluation only";

}  // namespace crackscan
