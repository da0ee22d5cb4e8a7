#pragma once
// One YAML of options for every stage of `crackscan run` (docs/pipeline.md). Sections:
// odometry, cleaning, keyframes, segmentation, refinement, fusion, measurement, inventory, crackmap,
// report.
// Every key is optional; unknown keys are errors naming the file and the key.
#include <cstddef>
#include <string>
#include <vector>

#include "cloud/clean.h"
#include "core/field_visitor.h"
#include "fusion/options.h"
#include "lio/options.h"
#include "measure/crack_map.h"
#include "measure/inventory.h"
#include "refine/classic_segmenter.h"
#include "refine/ridge_tracking.h"
#include "refine/refine.h"
#include "measure/stations.h"

namespace crackscan::pipeline {

/// Map cleaning: the struct, defaults and keys `crackscan clean` uses (cloud/clean.h).
using CleaningOptions = cloud::CleanOptions;

/// Base crack segmentation of the keyframe images.
struct SegmentationOptions {
  /// Model .pt ("" = the shipped models/crackseg-default.pt: $CRACKSCAN_MODEL, ./models, source tree).
  std::string model;
  /// Use the crack maps in this folder (<stamp s, 6 decimals>.png, e.g. the simulator's
  /// ground-truth masks/) instead of the model ("" = run the model).
  std::string masks_dir;
  /// Run the network at 1/downscale resolution (>= 1); 0 = automatic: images wider than
  /// auto_width_px are scaled to about that width (4096 x 3000 -> 2; the demo's 819 x 600 -> 1).
  /// The shipped model is trained for the rig at half resolution (docs/segmentation.md).
  double downscale = 0.0;
  int auto_width_px = 2048;  ///< [px] target width of the automatic downscale
  int tile = 2048;         ///< [px] tile side after downscale (2048: a half-resolution frame in one pass)
  int overlap = 128;       ///< [px] minimum tile overlap
  int tile_batch = 1;      ///< tiles per forward pass
  /// Cascade (seg::PredictOptions): a coarse pass at 1/cascade of the network's resolution, then
  /// that resolution only on tiles where the coarse probability reaches cascade_threshold
  /// (0 = off; frames under 1536 px at the network's resolution run in one pass anyway). Off by
  /// default: on walkway-slab it saved 12 % of the segmentation stage but the tiles' smaller
  /// context cost widths and cracks (docs/results/performance.md).
  int cascade = 0;
  double cascade_threshold = 0.1;  ///< [-] coarse probability that marks a fine tile
  int cascade_tile = 448;          ///< [px] fine tile side at the network's resolution (multiple of 16)
  double threshold = -1;   ///< crack probability threshold (< 0: the model's own)
  /// Remove long straight lines (formwork joints, saw cuts) and compact blobs (pores) from the
  /// masks, and their probability
  /// (seg/shape_filter.h, docs/segmentation.md).
  bool shape_filter = false;
  int threads = 2;         ///< LibTorch threads
  std::string device = "cpu";  ///< cpu | cuda | cuda:N (a CUDA build of LibTorch: docs/pretrained.md)
  void check() const;
};

template <class V>
void visitFields(SegmentationOptions& o, V& v) {
  v("model", o.model, "model .pt (\"\" = models/crackseg-default.pt)");
  v("masks_dir", o.masks_dir, "use these crack maps (<stamp>.png) instead of the model (\"\" = model)");
  v("downscale", o.downscale, "run the network at 1/downscale resolution (0 = automatic)");
  v("auto_width_px", o.auto_width_px, "[px] automatic downscale: about this image width");
  v("tile", o.tile, "[px] tile side");
  v("overlap", o.overlap, "[px] tile overlap");
  v("tile_batch", o.tile_batch, "tiles per forward pass");
  v("cascade", o.cascade, "coarse pass at 1/N of the network's resolution, fine tiles only where it may hold a crack (0 = off)");
  v("cascade_threshold", o.cascade_threshold, "coarse probability that marks a fine tile");
  v("cascade_tile", o.cascade_tile, "[px] fine tile side (multiple of 16)");
  v("threshold", o.threshold, "probability threshold (< 0: the model's)");
  v("shape_filter", o.shape_filter, "remove long straight lines (joints, saw cuts) and compact blobs (pores) from the masks");
  v("threads", o.threads, "LibTorch threads");
  v("device", o.device, "cpu | cuda | cuda:N (needs a CUDA build of LibTorch, docs/pretrained.md)");
}

/// Prompt-based refinement of the base masks (src/refine, docs/refinement.md).
struct RefinementOptions {
  std::string method = "classic";  ///< none | classic (no weights needed) | sam (needs a checkpoint)
  std::string sam_checkpoint;      ///< official SAM / MobileSAM checkpoint (method sam)
  std::string sam_model = "vit_b"; ///< vit_b | vit_l | vit_h | vit_t
  std::string merge = "replace";   ///< union | replace (refine::MergeRule; replace was chosen on validation data)
  refine::RefineOptions refine;    ///< prompts, QA (merge is set from `merge`)
  refine::ClassicOptions classic;  ///< the weight-free refiner
  /// Follow the dark ridge beyond the refined masks' ends (refine/ridge_tracking.h): the base
  /// network misses the thin ends of cracks.
  bool ridge_tracking = true;
  refine::RidgeTrackOptions ridge;
  void check() const;
};

template <class V>
void visitFields(RefinementOptions& o, V& v) {
  v("method", o.method, "none | classic | sam");
  v("sam_checkpoint", o.sam_checkpoint, "SAM checkpoint (method sam; also --sam-checkpoint)");
  v("sam_model", o.sam_model, "vit_b | vit_l | vit_h | vit_t");
  v("merge", o.merge, "union | replace: how accepted crops enter the final mask");
  visitFields(o.refine, v);
  auto classic = prefixKeys(v, "classic_");
  visitFields(o.classic, classic);
  v("ridge_tracking", o.ridge_tracking, "follow the dark ridge beyond the masks' ends (thin crack tails)");
  auto ridge = prefixKeys(v, "ridge_");
  visitFields(o.ridge, ridge);
}

/// 3D measurement (src/measure): stations, multi-view combination, inventory.
struct MeasurementOptions {
  measure::StationOptions stations;    ///< section "measurement"
  measure::InventoryOptions inventory; ///< section "inventory"
  /// Section "crackmap": crack maps per face of the member (measure/crack_map.h, docs/crack-maps.md).
  measure::CrackMapOptions crackmap;
  /// [m] only cloud points this close to a crack-labelled point are used for the planes (0 = all)
  double cloud_crop_m = 0.05;
  void check() const;
};

/// The "measurement" section: the station options and the cloud crop ("inventory" is its own section).
template <class V>
void visitFields(MeasurementOptions& o, V& v) {
  visitFields(o.stations, v);
  v("cloud_crop_m", o.cloud_crop_m, "[m] plane points only this close to crack points (0 = all)");
}

/// The HTML report.
struct ReportOptions {
  int overview_px = 640;            ///< [px] long side of each overview rendering
  int crops_per_crack = 3;          ///< image crops shown per crack
  int crop_px = 220;                ///< [px] side of a crop in the page
  double gt_match_radius_mm = 5.0;  ///< [mm] a measured station matches the nearest reference within this
  std::string gt_align = "se3";     ///< run frame -> ground truth: se3 (trajectory fit) | first (first pose)
  double gt_width_threshold_mm = 0.0;  ///< [mm] table 6 lists reference stations at least this wide
  int viewer_max_points = 1500000;     ///< [points] 3D view: budget of the page; the rest is left out
  int viewer_initial_points = 300000;  ///< [points] 3D view: drawn at load; more when zoomed or by the slider
  void check() const;
};

template <class V>
void visitFields(ReportOptions& o, V& v) {
  v("overview_px", o.overview_px, "[px] long side of the overview renderings");
  v("crops_per_crack", o.crops_per_crack, "image crops shown per crack");
  v("crop_px", o.crop_px, "[px] side of a crop");
  v("gt_match_radius_mm", o.gt_match_radius_mm, "[mm] --gt: station match radius");
  v("gt_align", o.gt_align, "--gt: run frame to ground truth by se3 (trajectory fit) or first (first pose)");
  v("gt_width_threshold_mm", o.gt_width_threshold_mm, "[mm] --gt: table 6 lists references at least this wide");
  v("viewer_max_points", o.viewer_max_points, "[points] 3D view: budget of the page (level of detail; the rest left out)");
  v("viewer_initial_points", o.viewer_initial_points, "[points] 3D view: drawn at load");
}

struct PipelineOptions {
  lio::LioOptions odometry = defaultOdometryOptions();
  CleaningOptions cleaning;
  fusion::KeyframeOptions keyframes;
  SegmentationOptions segmentation;
  RefinementOptions refinement;
  fusion::FusionOptions fusion;
  MeasurementOptions measurement;
  ReportOptions report;

  /// The pipeline's odometry defaults: 5 cm scan/map voxels (docs/odometry.md: the 2 cm library
  /// defaults are poor on the close-range slab, where most 2 cm neighbourhoods lie on one ring).
  static lio::LioOptions defaultOdometryOptions();
  /// Throws std::invalid_argument "section.field: reason".
  void check() const;
};

/// Reads a pipeline YAML over `base`; throws std::runtime_error naming the file and
/// "section.key" for unknown sections/keys, bad values and failed checks.
PipelineOptions loadPipelineOptions(const std::string& path, const PipelineOptions& base = {});
/// Same from YAML text (`what` names the source in errors).
PipelineOptions parsePipelineOptions(const std::string& yaml, const std::string& what,
                                     const PipelineOptions& base = {});
/// Every option with its value and a comment (unit, meaning): what `--print-config` prints.
std::string toYaml(const PipelineOptions& options);
/// The same as a Markdown reference (docs/options.md: `crackscan run --print-config --markdown`):
/// one table per section with key, value, unit and meaning.
std::string toMarkdown(const PipelineOptions& options);

}  // namespace crackscan::pipeline
