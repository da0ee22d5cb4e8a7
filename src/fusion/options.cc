#include "fusion/options.h"

#include <cmath>
#include <stdexcept>

namespace crackscan::fusion {
namespace {

void require(bool ok, const char* field, const std::string& why) {
  if (!ok) throw std::invalid_argument(std::string("FusionOptions.") + field + ": " + why);
}

}  // namespace

std::string toString(VisibilityMethod m) { return m == VisibilityMethod::kHpr ? "hpr" : "zbuffer"; }

VisibilityMethod visibilityMethodFromString(const std::string& s) {
  if (s == "hpr") return VisibilityMethod::kHpr;
  if (s == "zbuffer" || s == "z-buffer") return VisibilityMethod::kZBuffer;
  throw std::invalid_argument("visibility method '" + s + "': expected 'hpr' or 'zbuffer'");
}

void FusionOptions::check() const {
  require(min_depth_m > 0, "min_depth_m", "must be positive");
  require(max_depth_m > min_depth_m, "max_depth_m", "must exceed min_depth_m");
  require(image_border_px >= 0, "image_border_px", "must not be negative");
  require(std::isfinite(hpr_gamma) && hpr_gamma > -1 && hpr_gamma < 8, "hpr_gamma", "must be in (-1, 8)");
  require(zbuffer_scale >= 0 && zbuffer_scale <= 4, "zbuffer_scale", "must be in [0, 4] (0 = automatic)");
  require(zbuffer_cells_per_spacing > 0, "zbuffer_cells_per_spacing", "must be positive");
  require(zbuffer_splat_px >= 0 && zbuffer_splat_px <= 16, "zbuffer_splat_px", "must be in [0, 16]");
  require(zbuffer_tolerance_m >= 0, "zbuffer_tolerance_m", "must not be negative");
  require(zbuffer_tolerance_rel >= 0, "zbuffer_tolerance_rel", "must not be negative");
  require(max_incidence_deg > 0 && max_incidence_deg <= 90, "max_incidence_deg", "must be in (0, 90]");
  require(back_face_tolerance >= -1 && back_face_tolerance < 1, "back_face_tolerance", "must be in [-1, 1) (a cosine)");
  require(lambda1 >= 0 && lambda2 >= 0 && lambda1 + lambda2 > 0, "lambda1/lambda2",
          "must be non-negative and not both zero");
  require(incidence_weight_power >= 0, "incidence_weight_power", "must not be negative");
  require(ideal_distance_m > 0, "ideal_distance_m", "must be positive");
  require(distance_sigma_m > 0, "distance_sigma_m", "must be positive");
  require(top_views >= 1 && top_views <= 64, "top_views", "must be in [1, 64]");
  require(label_threshold > 0 && label_threshold <= 1, "label_threshold", "must be in (0, 1]");
  require(normal_neighbours >= 3 && normal_neighbours <= 256, "normal_neighbours", "must be in [3, 256]");
}

void KeyframeOptions::check() const {
  auto req = [](bool ok, const char* field, const char* why) {
    if (!ok) throw std::invalid_argument(std::string("KeyframeOptions.") + field + ": " + why);
  };
  req(min_translation_m >= 0, "min_translation_m", "must not be negative");
  req(min_rotation_deg >= 0, "min_rotation_deg", "must not be negative");
  req(min_overlap >= 0 && min_overlap <= 1, "min_overlap", "must be in [0, 1]");
  req(overlap_samples >= 1, "overlap_samples", "must be at least 1");
}

}  // namespace crackscan::fusion
