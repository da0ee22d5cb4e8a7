#include "seg/train.h"

#include <ATen/CPUGeneratorImpl.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <numeric>
#include <stdexcept>

#include "core/atomic_file.h"
#include "core/seed_split.h"
#include "seg/backbone_import.h"
#include "seg/model_io.h"

namespace crackscan::seg {

namespace fs = std::filesystem;

torch::Tensor bceDiceLoss(const torch::Tensor& logits, const torch::Tensor& target,
                          double dice_weight) {
  auto bce = torch::binary_cross_entropy_with_logits(logits, target);
  if (dice_weight <= 0) return bce;
  auto p = torch::sigmoid(logits);
  // Soft Dice over the whole batch (stable when single crops have no crack).
  const auto inter = (p * target).sum();
  const auto denom = p.sum() + target.sum();
  auto dice = 1.0 - (2.0 * inter + 1.0) / (denom + 1.0);
  return bce + dice_weight * dice;
}

void TrainOptions::check() const {
  if (data.empty()) throw std::invalid_argument("TrainOptions.data: no training folder");
  if (epochs < 1) throw std::invalid_argument("TrainOptions.epochs must be >= 1");
  if (batch < 1) throw std::invalid_argument("TrainOptions.batch must be >= 1");
  if (!(lr > 0)) throw std::invalid_argument("TrainOptions.lr must be > 0");
  if (optimizer != "adamw" && optimizer != "sgd")
    throw std::invalid_argument("TrainOptions.optimizer must be adamw or sgd");
  if (val_fraction < 0 || val_fraction >= 1)
    throw std::invalid_argument("TrainOptions.val_fraction must be in [0, 1)");
  if (val_seed < -1) throw std::invalid_argument("TrainOptions.val_seed must be >= 0, or -1 for seed + 7");
  if (out_dir.empty()) throw std::invalid_argument("TrainOptions.out_dir is empty");
  if (threads < 1) throw std::invalid_argument("TrainOptions.threads must be >= 1");
  if (!init.empty() && !backbone_weights.empty())
    throw std::invalid_argument("TrainOptions: init (a crackscan model) and backbone_weights (torchvision) exclude each other");
  if (clahe_clip < 0 && clahe_clip != -1)
    throw std::invalid_argument("TrainOptions.clahe_clip must be >= 0, or -1 to keep the model's");
  model.check();
  aug.check();
  val_predict.check();
}

void saveCheckpoint(const std::string& path, DeepLabV3Plus& net, torch::optim::Optimizer& optim,
                    const CheckpointState& st, const std::string& config_json) {
  torch::serialize::OutputArchive root, m, o;
  net->save(m);
  optim.save(o);
  root.write("model", m);
  root.write("optimizer", o);
  root.write("epoch", c10::IValue(static_cast<int64_t>(st.epoch)));
  root.write("best_val_iou", c10::IValue(st.best_val_iou));
  root.write("best_epoch", c10::IValue(static_cast<int64_t>(st.best_epoch)));
  root.write("config", c10::IValue(config_json));
  root.write("torch_rng", at::detail::getDefaultCPUGenerator().get_state(), true);
  const std::string tmp = path + ".tmp.ckpt";
  root.save_to(tmp);
  fs::rename(tmp, path);
}

CheckpointState loadCheckpoint(const std::string& path, DeepLabV3Plus& net,
                               torch::optim::Optimizer& optim) {
  torch::serialize::InputArchive root, m, o;
  try {
    root.load_from(path);
  } catch (const std::exception& e) {
    throw std::runtime_error("checkpoint: cannot read '" + path + "': " + e.what());
  }
  if (!root.try_read("model", m))
    throw std::runtime_error("checkpoint '" + path + "': no 'model' section");
  loadWeightsChecked(*net, m, "checkpoint '" + path + "'");
  if (!root.try_read("optimizer", o))
    throw std::runtime_error("checkpoint '" + path + "': no 'optimizer' section");
  optim.load(o);
  CheckpointState st;
  c10::IValue v;
  if (!root.try_read("epoch", v)) throw std::runtime_error("checkpoint '" + path + "': no 'epoch'");
  st.epoch = static_cast<int>(v.toInt());
  if (root.try_read("best_val_iou", v)) st.best_val_iou = v.toDouble();
  if (root.try_read("best_epoch", v)) st.best_epoch = static_cast<int>(v.toInt());
  torch::Tensor rng;
  if (root.try_read("torch_rng", rng, true))
  {
    at::Generator gen = at::detail::getDefaultCPUGenerator();  // a handle sharing the default
    gen.set_state(rng);
  }
  return st;
}

namespace {

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  // splitmix64-style combination for per-sample seeds.
  std::uint64_t z = a * 0x9E3779B97F4A7C15ULL + b + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

struct Batch {
  torch::Tensor x, y;
};

Batch makeBatch(const std::vector<Sample>& data, const std::vector<std::size_t>& order,
                std::size_t begin, std::size_t end, const AugmentOptions& aug,
                const Normalization& norm, std::uint64_t seed, int epoch) {
  std::vector<torch::Tensor> xs, ys;
  for (std::size_t k = begin; k < end; ++k) {
    std::mt19937_64 rng(mix(mix(seed, static_cast<std::uint64_t>(epoch)), k));
    const Sample a = augment(data[order[k]], aug, rng);
    xs.push_back(imageToTensor(a.image, norm));
    ys.push_back(torch::from_blob(const_cast<uchar*>(a.mask.data), {1, 1, a.mask.rows, a.mask.cols},
                                  torch::kUInt8)
                     .to(torch::kFloat32));
  }
  return {torch::cat(xs, 0), torch::cat(ys, 0)};
}

nlohmann::json optionsJson(const TrainOptions& o, const SegModelConfig& cfg) {
  return {{"data", o.data},       {"val", o.val},         {"val_fraction", o.val_fraction},
          {"val_seed", o.val_seed},                       {"subset", o.subset},   {"subset_seed", o.subset_seed},
          {"epochs", o.epochs},   {"batch", o.batch},     {"crop", o.aug.crop},
          {"samples_per_epoch", o.samples_per_epoch},     {"optimizer", o.optimizer},
          {"lr", o.lr},           {"weight_decay", o.weight_decay},
          {"dice_weight", o.dice_weight},                 {"seed", o.seed},
          {"init", o.init},       {"backbone_init", o.backbone_init},
          {"device", o.device},   {"model", configToJson(cfg)},
          {"scale_min", o.aug.scale_min},                 {"scale_max", o.aug.scale_max},
          {"area_zoom_out", o.aug.area_zoom_out},         {"mask_coverage", o.aug.mask_coverage},
          {"line_distractor_prob", o.aug.line_distractor_prob},
          {"fade_prob", o.aug.fade_prob},                 {"fade_max", o.aug.fade_max},
          {"command", o.command_line}};
}

}  // namespace

TrainResult train(const TrainOptions& opt, const TrainCallback& cb) {
  opt.check();
  const torch::Device device = parseDevice(opt.device);  // before loading data: fail fast
  torch::set_num_threads(opt.threads);
  torch::manual_seed(opt.seed);
  ensureDirectory(opt.out_dir);

  // Data.
  auto train_paths = listSamples(opt.data);
  if (opt.subset > 0) train_paths = selectSubset(train_paths, opt.subset, opt.subset_seed);
  std::vector<SamplePath> val_paths;
  if (!opt.val.empty()) {
    val_paths = listSamples(opt.val);
  } else if (opt.val_fraction > 0) {
    const std::uint64_t split_seed = opt.val_seed >= 0 ? static_cast<std::uint64_t>(opt.val_seed) : opt.seed + 7;
    auto split = holdOut(train_paths, opt.val_fraction, split_seed);
    train_paths = std::move(split.train);
    val_paths = std::move(split.val);
  }
  const auto train_data = loadSamples(train_paths);
  const auto val_data = loadSamples(val_paths);

  // Model.
  DeepLabV3Plus net{nullptr};
  Normalization norm = opt.norm;
  if (!opt.init.empty()) {
    LoadedModel init = loadModel(opt.init);
    net = init.net;
    norm = init.norm;
  } else {
    net = DeepLabV3Plus(opt.model);
    if (!opt.backbone_weights.empty()) {
      importTorchvisionBackbone(*net, opt.backbone_weights,
                              opt.backbone_init.empty() ? "backbone weights" : opt.backbone_init);
      // ImageNet weights expect ImageNet statistics; the CLAHE settings stay as given.
      const Normalization in = imageNetNormalization();
      for (int c = 0; c < 3; ++c) norm.mean[c] = in.mean[c], norm.std[c] = in.std[c];
    }
  }
  net->to(device);
  if (opt.clahe_clip >= 0) norm.clahe_clip = opt.clahe_clip;
  if (opt.clahe_tile_px > 0) norm.clahe_tile_px = opt.clahe_tile_px;
  norm.check();
  const SegModelConfig cfg = net->config();
  net->train();

  std::unique_ptr<torch::optim::Optimizer> optim;
  if (opt.optimizer == "adamw")
    optim = std::make_unique<torch::optim::AdamW>(
        net->parameters(), torch::optim::AdamWOptions(opt.lr).weight_decay(opt.weight_decay));
  else
    optim = std::make_unique<torch::optim::SGD>(
        net->parameters(),
        torch::optim::SGDOptions(opt.lr).momentum(0.9).weight_decay(opt.weight_decay));

  const nlohmann::json meta_opts = optionsJson(opt, cfg);
  CheckpointState st;
  if (!opt.resume.empty()) st = loadCheckpoint(opt.resume, net, *optim);

  const std::size_t per_epoch =
      opt.samples_per_epoch > 0 ? static_cast<std::size_t>(opt.samples_per_epoch) : train_data.size();
  const int iters = static_cast<int>((per_epoch + opt.batch - 1) / opt.batch);
  const int64_t total_iters = static_cast<int64_t>(iters) * opt.epochs;

  TrainEvent ev;
  ev.epochs = opt.epochs;
  ev.iters = iters;
  ev.train_images = train_data.size();
  ev.val_images = val_data.size();
  ev.parameters = parameterCount(*net);
  ev.epoch = st.epoch;
  ev.kind = TrainEvent::kStart;
  if (cb) cb(ev);

  TrainResult res;
  res.model_path = (fs::path(opt.out_dir) / "model.pt").string();
  const std::string best_path = (fs::path(opt.out_dir) / "best.pt").string();
  const std::string ckpt_path = (fs::path(opt.out_dir) / "checkpoint.pt").string();
  nlohmann::json history = nlohmann::json::array();
  if (!opt.resume.empty() && fs::exists(fs::path(opt.out_dir) / "history.json")) {
    try {
      std::ifstream hin((fs::path(opt.out_dir) / "history.json").string());
      hin >> history;
    } catch (...) {
      history = nlohmann::json::array();
    }
  }

  for (int epoch = st.epoch; epoch < opt.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    net->train();
    // Epoch order: a permutation per pass over the data, from (seed, epoch) only.
    std::vector<std::size_t> order;
    std::mt19937_64 orng(mix(opt.seed, 1000 + static_cast<std::uint64_t>(epoch)));
    while (order.size() < per_epoch) {
      std::vector<std::size_t> perm(train_data.size());
      std::iota(perm.begin(), perm.end(), 0);
      for (std::size_t i = perm.size() - 1; i > 0; --i) std::swap(perm[i], perm[orng() % (i + 1)]);
      order.insert(order.end(), perm.begin(), perm.end());
    }
    order.resize(per_epoch);
    auto load = [&](int it) {
      const std::size_t b = static_cast<std::size_t>(it) * opt.batch;
      return makeBatch(train_data, order, b, std::min(per_epoch, b + opt.batch), opt.aug, norm,
                       opt.seed, epoch);
    };
    // Background loader: the next batch is augmented while this one trains.
    std::future<Batch> next = std::async(std::launch::async, load, 0);
    double loss_sum = 0;
    for (int it = 0; it < iters; ++it) {
      Batch batch = next.get();
      if (it + 1 < iters) next = std::async(std::launch::async, load, it + 1);
      if (batch.x.size(0) < 2 && iters > 1) continue;  // BatchNorm needs > 1 sample
      const int64_t g = static_cast<int64_t>(epoch) * iters + it;
      double lr = opt.lr * std::pow(1.0 - static_cast<double>(g) / total_iters, opt.poly_power);
      if (g < opt.warmup_iters) lr *= static_cast<double>(g + 1) / opt.warmup_iters;
      for (auto& group : optim->param_groups()) group.options().set_lr(lr);
      optim->zero_grad();
      auto loss = bceDiceLoss(net->forward(batch.x.to(device)), batch.y.to(device), opt.dice_weight);
      loss.backward();
      optim->step();
      loss_sum += loss.item<double>();
      ev.kind = TrainEvent::kIteration;
      ev.epoch = epoch + 1;
      ev.iter = it + 1;
      ev.loss = loss_sum / (it + 1);
      ev.lr = lr;
      ev.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (cb) cb(ev);
    }
    res.final_loss = ev.loss;

    ev.val_iou = ev.val_f1 = -1;
    ev.best = false;
    if (!val_data.empty()) {
      net->eval();
      const SegMetrics m = evaluate(net, norm, val_data, opt.threshold, opt.val_predict);
      ev.val_iou = m.iou();
      ev.val_f1 = m.total.f1();
      if (ev.val_iou > st.best_val_iou) {
        st.best_val_iou = ev.val_iou;
        st.best_epoch = epoch + 1;
        ev.best = true;
        nlohmann::json meta = {{"training", meta_opts}, {"epoch", epoch + 1},
                               {"val_iou", ev.val_iou}, {"scene_seed_split", kSeedSplitRule}};
        saveModel(net, norm, opt.threshold, best_path, meta);
      }
      net->train();
    }
    st.epoch = epoch + 1;
    nlohmann::json meta = {{"training", meta_opts}, {"epoch", epoch + 1}, {"scene_seed_split", kSeedSplitRule}};
    if (ev.val_iou >= 0) meta["val_iou"] = ev.val_iou;
    saveModel(net, norm, opt.threshold, res.model_path, meta);
    saveCheckpoint(ckpt_path, net, *optim, st, meta_opts.dump());
    ev.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    history.push_back({{"epoch", epoch + 1}, {"loss", ev.loss}, {"lr", ev.lr},
                       {"val_iou", ev.val_iou}, {"val_f1", ev.val_f1}, {"seconds", ev.seconds}});
    writeFileAtomically((fs::path(opt.out_dir) / "history.json").string(), history.dump(2) + "\n");
    ev.kind = TrainEvent::kEpoch;
    if (cb) cb(ev);
  }
  res.epochs_done = st.epoch;
  res.best_val_iou = st.best_val_iou;
  res.best_epoch = st.best_epoch;
  if (st.best_epoch > 0) res.best_model_path = best_path;
  return res;
}

}  // namespace crackscan::seg
