// `crackscan segment`: train here; predict and refine in cmd_segment_predict.cc, eval in cmd_segment_eval.cc.
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <memory>

#include "app/commands.h"
#include "app/segment_args.h"
#include "seg/model_io.h"
#include "seg/train.h"
#ifdef CRACKSCAN_WITH_SAM
#include "sam/checkpoint.h"
#endif

namespace crackscan::app {

void addSegmentCommand(CLI::App& app) {
  auto* seg = app.add_subcommand("segment", "2D crack segmentation (DeepLabv3+): train, predict, eval, refine");
  seg->require_subcommand(1);
  addSegmentTrainCommand(*seg);
  addSegmentPredictCommand(*seg);
  addSegmentEvalCommand(*seg);
  addSegmentRefineCommand(*seg);
}

void addSegmentTrainCommand(CLI::App& segment) {
  auto* tr = segment.add_subcommand("train", "Train or fine-tune a DeepLabv3+ crack model");
  struct TrainArgs {
    seg::TrainOptions t;
    int threads = 2;
    std::string preset;
  };
  auto args = std::make_shared<TrainArgs>();
  auto& t = args->t;
  tr->add_option("--data", t.data, "training roots (images/ + masks/), repeatable")->required();
  tr->add_option("--val", t.val, "validation roots (repeatable)");
  tr->add_option("--val-fraction", t.val_fraction, "hold out this fraction of --data for validation")
      ->capture_default_str();
  tr->add_option("--val-seed", t.val_seed,
                 "seed of the --val-fraction hold-out (-1 = --seed + 7; a fine-tune passes its parent's)")
      ->capture_default_str();
  tr->add_option("--shots", t.subset, "K-shot: use K images of --data (0 = all), fixed --shots-seed")
      ->capture_default_str();
  tr->add_option("--shots-seed", t.subset_seed, "seed of the K-shot subset")->capture_default_str();
  tr->add_option("--backbone", t.model.backbone, "resnet18 | resnet34 | resnet50 | resnet101 | mobilenet_v3_large (OS 16)")
      ->capture_default_str();
  tr->add_option("--width", t.model.width, "backbone stem width (64 = standard ResNet)")
      ->capture_default_str();
  tr->add_option("--output-stride", t.model.output_stride, "16 or 8")->capture_default_str();
  tr->add_option("--aspp-channels", t.model.aspp_channels, "ASPP width")->capture_default_str();
  tr->add_option("--decoder-channels", t.model.decoder_channels, "decoder width")->capture_default_str();
  tr->add_option("--low-level-channels", t.model.low_level_channels, "low-level projection width")
      ->capture_default_str();
  tr->add_option("--epochs", t.epochs, "epochs")->capture_default_str();
  tr->add_option("--crop", t.aug.crop, "training crop side [px]")->capture_default_str();
  tr->add_option("--batch", t.batch, "batch size")->capture_default_str();
  tr->add_option("--samples-per-epoch", t.samples_per_epoch, "crops per epoch (0 = one per image)")
      ->capture_default_str();
  tr->add_option("--lr", t.lr, "base learning rate (poly decay)")->capture_default_str();
  tr->add_option("--optimizer", t.optimizer, "adamw | sgd")->capture_default_str();
  tr->add_option("--weight-decay", t.weight_decay, "weight decay")->capture_default_str();
  tr->add_option("--warmup", t.warmup_iters, "linear warm-up iterations")->capture_default_str();
  tr->add_option("--dice-weight", t.dice_weight, "weight of the Dice term (0 = BCE only)")
      ->capture_default_str();
  tr->add_option("--scale-min", t.aug.scale_min, "augmentation zoom min")->capture_default_str();
  tr->add_option("--scale-max", t.aug.scale_max, "augmentation zoom max")->capture_default_str();
  tr->add_flag("--area-zoom-out", t.aug.area_zoom_out,
              "zoom out by area averaging; crack label where coverage >= --mask-coverage");
  tr->add_option("--mask-coverage", t.aug.mask_coverage, "with --area-zoom-out: crack label coverage")
      ->capture_default_str();
  tr->add_option("--line-distractors", t.aug.line_distractor_prob,
                 "probability per crop of drawing straight dark non-crack lines")->capture_default_str();
  tr->add_option("--fade", t.aug.fade_prob, "probability per crop of fading the cracks")
      ->capture_default_str();
  tr->add_option("--fade-max", t.aug.fade_max, "largest fade towards the background (0-1)")
      ->capture_default_str();
  tr->add_option("--clahe", t.clahe_clip,
                 "input CLAHE clip limit of the trained model (0 = off; -1 = the --init model's)")
      ->capture_default_str();
  tr->add_option("--clahe-tile", t.clahe_tile_px, "[px] input CLAHE tile side (0 = keep)")->capture_default_str();
  tr->add_option("--seed", t.seed, "random seed")->capture_default_str();
  tr->add_option("--threads", args->threads, "torch threads")->capture_default_str();
  tr->add_option("--out", t.out_dir, "output folder")->required();
  tr->add_option("--resume", t.resume, "checkpoint.pt to continue from");
  tr->add_option("--init", t.init,
                 "model .pt to fine-tune from (its JSON sets the architecture), or a torchvision "
                 "checkpoint (resnet50-*.pth, mobilenet_v3_large-*.pth; no .json beside it) for the --backbone");
  tr->add_option("--preset", args->preset,
                 "paper: ResNet-101, width 64, OS 16, ASPP 256, decoder 256, low-level 48, SGD, "
                 "batch 32, lr 0.01 (given options override it)")
      ->check(CLI::IsMember({"paper"}));
  tr->add_option("--device", t.device, "cpu | cuda | cuda:N")->capture_default_str();
  tr->add_option("--val-tile", t.val_predict.tile, "validation tile [px]")->capture_default_str();
  tr->callback([args, tr] {
    seg::TrainOptions t = args->t;
    t.threads = args->threads;
    if (args->preset == "paper") {
      // The paper's DeepLabv3+ (method.md section 1); options given on the command line win.
      auto unset = [tr](const char* name) { return tr->get_option(name)->count() == 0; };
      const seg::SegModelConfig p = seg::SegModelConfig::paperResNet101();
      if (unset("--backbone")) t.model.backbone = p.backbone;
      if (unset("--width")) t.model.width = p.width;
      if (unset("--output-stride")) t.model.output_stride = p.output_stride;
      if (unset("--aspp-channels")) t.model.aspp_channels = p.aspp_channels;
      if (unset("--decoder-channels")) t.model.decoder_channels = p.decoder_channels;
      if (unset("--low-level-channels")) t.model.low_level_channels = p.low_level_channels;
      if (unset("--optimizer")) t.optimizer = "sgd";
      if (unset("--batch")) t.batch = 32;
      if (unset("--lr")) t.lr = 0.01;
    }
    if (!t.init.empty() && !std::filesystem::exists(seg::metaPathFor(t.init))) {
      // No crackscan JSON beside it: a torchvision state dict (torch.save zip + pickle).
#ifdef CRACKSCAN_WITH_SAM
      const sam::StateDict sd = sam::readStateDict(t.init);
      t.backbone_weights = sd.tensors;
      t.backbone_init = t.init;
      t.init.clear();
      if (tr->get_option("--width")->count() == 0) t.model.width = 64;  // torchvision's ResNets
      spdlog::info("init: torchvision {} backbone from {} ({} tensors)", t.model.backbone,
                   t.backbone_init, sd.size());
#else
      throw std::runtime_error("--init " + t.init +
                               ": no .json beside it, and this build has no checkpoint reader (src/sam)");
#endif
    }
    t.command_line = commandLine();
    const auto start = std::chrono::steady_clock::now();
    auto cb = [start](const seg::TrainEvent& e) {
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (e.kind == seg::TrainEvent::kStart) {
        spdlog::info("train: {} images, {} validation, {} parameters, {} iterations/epoch, from epoch {}",
                     e.train_images, e.val_images, e.parameters, e.iters, e.epoch);
      } else if (e.kind == seg::TrainEvent::kIteration) {
        if (e.iter % 10 == 0 || e.iter == e.iters)
          spdlog::info("epoch {}/{} iter {}/{} loss {:.4f} lr {:.2e} ({:.2f} s/iter, {:.0f} s total)",
                       e.epoch, e.epochs, e.iter, e.iters, e.loss, e.lr, e.seconds / e.iter, el);
      } else {
        spdlog::info("epoch {}/{} done: loss {:.4f} val IoU {:.4f} F1 {:.4f}{} ({:.0f} s, {:.0f} s total)",
                     e.epoch, e.epochs, e.loss, e.val_iou, e.val_f1, e.best ? " (best)" : "",
                     e.seconds, el);
      }
    };
    const auto r = seg::train(t, cb);
    spdlog::info("trained {} epochs; last weights {}; best val IoU {:.4f} at epoch {} ({})",
                 r.epochs_done, r.model_path, r.best_val_iou, r.best_epoch, r.best_model_path);
  });
}

}  // namespace crackscan::app
