#pragma once
// Training and fine-tuning: BCE + Dice loss, poly LR, per-epoch validation (crack IoU) and
// resumable checkpoints (model + optimizer + epoch + RNG).
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "seg/dataset.h"
#include "seg/infer.h"
#include "seg/model.h"

namespace crackscan::seg {

/// Loss for rare foreground (2-4 % crack pixels): BCE on logits + dice_weight * soft Dice.
torch::Tensor bceDiceLoss(const torch::Tensor& logits, const torch::Tensor& target,
                          double dice_weight = 1.0);

struct TrainOptions {
  std::vector<std::string> data;     ///< training roots (images/ + masks/)
  std::vector<std::string> val;      ///< validation roots (optional)
  double val_fraction = 0;           ///< else hold out this fraction of `data` (fixed seed)
  /// Seed of that hold-out; -1 = `seed` + 7. A fine-tune passes its parent's split seed so that it
  /// does not validate on images the parent trained on.
  std::int64_t val_seed = -1;
  std::size_t subset = 0;            ///< K-shot: use K training images (0 = all), fixed `subset_seed`
  std::uint64_t subset_seed = 10;
  SegModelConfig model;
  AugmentOptions aug;
  Normalization norm;
  /// Override of the input CLAHE (Normalization::clahe_clip) of the trained model; -1 = keep the
  /// --init model's (or `norm`'s). 0 turns it off.
  float clahe_clip = -1;
  int clahe_tile_px = 0;  ///< [px] override of Normalization::clahe_tile_px; 0 = keep
  int epochs = 30;
  int batch = 8;
  int samples_per_epoch = 0;         ///< crops per epoch (0 = one per training image)
  std::string optimizer = "adamw";   ///< adamw | sgd (momentum 0.9)
  double lr = 1e-3;                  ///< base learning rate (poly decay, power 0.9, per iteration)
  double weight_decay = 1e-4;
  double poly_power = 0.9;
  int warmup_iters = 0;              ///< linear warm-up iterations
  double dice_weight = 1.0;
  float threshold = 0.5f;            ///< for validation IoU and the saved model
  std::uint64_t seed = 1;
  int threads = 2;                   ///< torch intra-op threads
  std::string out_dir;               ///< checkpoint.pt, model.pt/.json, best.pt/.json, history.json
  std::string resume;                ///< checkpoint to continue from
  std::string init;                  ///< model file to start from (fine-tuning); its JSON sets the architecture
  /// torchvision ResNet state dict for the backbone of a fresh `model` (seg/backbone_import.h; read
  /// from `backbone_init` by the caller with sam::readStateDict). Sets the ImageNet normalisation.
  std::map<std::string, torch::Tensor> backbone_weights;
  std::string backbone_init;         ///< the file `backbone_weights` came from (recorded in the JSON)
  std::string device = "cpu";        ///< cpu | cuda | cuda:N (seg::parseDevice)
  PredictOptions val_predict;        ///< validation inference
  std::string command_line;          ///< recorded in the model JSON
  void check() const;
};

struct TrainEvent {
  enum Kind { kStart, kIteration, kEpoch } kind = kIteration;
  int epoch = 0, epochs = 0;         ///< 1-based epoch
  int iter = 0, iters = 0;           ///< within the epoch
  double loss = 0;                   ///< running mean over the epoch
  double lr = 0;
  double val_iou = -1;               ///< -1 when no validation set
  double val_f1 = -1;
  double seconds = 0;                ///< epoch wall time so far
  bool best = false;
  std::size_t train_images = 0, val_images = 0;
  int64_t parameters = 0;
};
using TrainCallback = std::function<void(const TrainEvent&)>;

struct TrainResult {
  int epochs_done = 0;
  double final_loss = 0;
  double best_val_iou = -1;
  int best_epoch = 0;
  std::string model_path;       ///< last-epoch weights
  std::string best_model_path;  ///< best validation weights (empty without validation)
};

TrainResult train(const TrainOptions& opt, const TrainCallback& cb = {});

/// Checkpoint I/O (exposed for tests).
struct CheckpointState {
  int epoch = 0;                 ///< epochs completed
  double best_val_iou = -1;
  int best_epoch = 0;
};
void saveCheckpoint(const std::string& path, DeepLabV3Plus& net, torch::optim::Optimizer& optim,
                    const CheckpointState& st, const std::string& config_json);
/// Restores net, optimizer and torch RNG; returns the state. Throws naming the file/key on mismatch.
CheckpointState loadCheckpoint(const std::string& path, DeepLabV3Plus& net,
                               torch::optim::Optimizer& optim);

}  // namespace crackscan::seg
