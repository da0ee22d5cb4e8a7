#pragma once
// Model files: "<name>.pt" (LibTorch archive of parameters + buffers) beside "<name>.json"
// (architecture, normalisation, threshold). Loading rebuilds the network from the JSON and checks
// every tensor's key and shape.
#include <nlohmann/json.hpp>

#include <string>

#include "seg/dataset.h"
#include "seg/model.h"

namespace crackscan::seg {

struct LoadedModel {
  DeepLabV3Plus net{nullptr};
  Normalization norm;
  float threshold = 0.5f;       ///< on the crack probability
  nlohmann::json meta;          ///< the whole JSON (training provenance etc.)
};

nlohmann::json configToJson(const SegModelConfig& c);
/// Missing keys keep their defaults; throws std::runtime_error naming a key with the wrong type
/// (integer fields must be JSON integers that fit an int), std::invalid_argument from
/// SegModelConfig::check.
SegModelConfig configFromJson(const nlohmann::json& j);

/// What "<name>.json" says: the network to build, its input normalisation, its threshold.
struct ModelDescription {
  SegModelConfig config;
  Normalization norm;
  float threshold = 0.5f;  ///< on the crack probability
  nlohmann::json meta;     ///< the whole JSON
};

/// Reads and checks a model description (the JSON beside the weights) without building the
/// network: an object with a "model" object (SegModelConfig::check, and sizes no trained model
/// exceeds: width <= 256, channels <= 2048, at most 16 ASPP rates each <= 1024), an optional "input"
/// object (Normalization::check) and "threshold" (a number in [0, 1]). Throws std::runtime_error
/// naming the file and the field.
ModelDescription readModelDescription(const std::string& meta_path);

/// "<x>.pt" -> "<x>.json".
std::string metaPathFor(const std::string& weights_path);

/// Writes weights + JSON (extra fields from `extra_meta` are kept, e.g. the training command).
void saveModel(DeepLabV3Plus& net, const Normalization& norm, float threshold,
               const std::string& weights_path, const nlohmann::json& extra_meta = {});

/// Loads a model; throws std::runtime_error naming the file and, for weights, the missing,
/// unexpected or mis-shaped key with both shapes. The net is returned in eval mode.
LoadedModel loadModel(const std::string& weights_path);

/// The shipped default model: `$CRACKSCAN_MODEL`, else `models/crackseg-default.pt` in the working
/// directory, else in `source_dir` (the source tree); the first that exists (else the relative path).
std::string defaultModelPath(const std::string& source_dir = "");

/// Copies weights from an archive into `net`, checking keys and shapes (used by loadModel and
/// --init). `what` names the source in error messages.
void loadWeightsChecked(torch::nn::Module& net, torch::serialize::InputArchive& archive,
                        const std::string& what);

}  // namespace crackscan::seg
