#pragma once
// Options of the multi-view fusion stage (docs/fusion.md). Paper section 3.3; the defaults that
// differ from the paper are chosen for the close-range handheld rig (0.3-1 m stand-off).
#include <cstddef>
#include <string>

namespace crackscan::fusion {

enum class VisibilityMethod { kHpr, kZBuffer };

std::string toString(VisibilityMethod m);
/// Accepts "hpr" and "zbuffer"; throws std::invalid_argument otherwise.
VisibilityMethod visibilityMethodFromString(const std::string& s);
inline void parseOption(const std::string& s, VisibilityMethod& m) { m = visibilityMethodFromString(s); }

struct FusionOptions {
  // Frustum.
  double min_depth_m = 0.1;     ///< [m] points closer than this (camera z) are culled
  double max_depth_m = 10.0;    ///< [m] points farther than this are culled
  double image_border_px = 1.0; ///< [px] points projecting closer to the image border are culled

  // Visibility.
  VisibilityMethod visibility = VisibilityMethod::kZBuffer;
  /// HPR (Katz 2007): flip radius R = max_dist * 10^gamma; larger gamma keeps more points.
  double hpr_gamma = 3.0;
  /// Z-buffer resolution as a fraction of the image (0.25: 1024 x 750 for 4096 x 3000) [-];
  /// 0 = automatic: a buffer cell is 1 / zbuffer_cells_per_spacing of the cloud's median point
  /// spacing projected at the view's median depth (capped at the image resolution).
  double zbuffer_scale = 0.0;
  double zbuffer_cells_per_spacing = 2.0;  ///< [-] for the automatic scale
  /// Each point covers (2 r + 1)^2 buffer pixels, so background points cannot show through the
  /// gaps between foreground points [buffer px].
  int zbuffer_splat_px = 1;
  /// A point is visible when z <= buffer + tol_abs + tol_rel * z [m], [-].
  double zbuffer_tolerance_m = 0.005;
  double zbuffer_tolerance_rel = 0.0;
  /// Optional incidence test with the point normal: views seeing the surface at more than this
  /// angle from its normal are ignored (90 = off, as in the paper) [deg].
  double max_incidence_deg = 90.0;
  /// Back-face culling: a view that sees a point's surface from behind (outward normal n and
  /// camera-to-point ray r with n.r > back_face_tolerance) is ignored. It needs outward normals:
  /// `normals_outward` (the cloud's nx ny nz point out of the surface), or the driver orients them
  /// towards the LiDAR origin at each point's `time` (dense-map clouds). Without either it is off,
  /// and each normal is turned towards its best view instead (the paper's behaviour).
  bool back_face_culling = true;
  double back_face_tolerance = 0.1;  ///< [-] cosine; 0.1 lets views up to ~96 deg from the normal through
  bool normals_outward = false;      ///< the input normals are oriented out of the surface

  // Weights (paper section 3.3): w = l1 S1 + l2 S2,
  // S1 = cos(angle between camera-to-point ray and optical axis), S2 = exp(-(d - d0)^2 / (2 sigma^2)).
  double lambda1 = 0.5;  ///< [-] weight of S1 (paper: l1 = l2)
  double lambda2 = 0.5;  ///< [-] weight of S2
  /// Ideal range [m]. The paper's example is 2 m for its setting; this rig works at 0.3-1 m and its
  /// best resolution (0.07-0.11 mm/px) is at 0.3-0.5 m, so 0.5 m.
  double ideal_distance_m = 0.5;
  double distance_sigma_m = 0.3;  ///< [m] width of the range preference
  std::size_t top_views = 5;      ///< [-] views kept per point (reference code: 5)
  /// [-] beyond the paper: w is multiplied by cos(angle between the view ray and the point normal)^p,
  /// so that grazing views (whose pixels smear across the surface) rank below facing ones; 0 = off.
  double incidence_weight_power = 0.0;

  // Labels.
  double label_threshold = 0.5;  ///< [-] crack_label = crack_prob >= threshold

  // Normals (estimated when the cloud has no nx ny nz).
  int normal_neighbours = 16;  ///< [-] k of the PCA neighbourhood

  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// The YAML keys of FusionOptions (core/field_visitor.h).
template <class V>
void visitFields(FusionOptions& o, V& v) {
  v("min_depth_m", o.min_depth_m, "[m] frustum near limit");
  v("max_depth_m", o.max_depth_m, "[m] frustum far limit");
  v("image_border_px", o.image_border_px, "[px] margin inside the image");
  v("visibility", o.visibility, "zbuffer | hpr");
  v("hpr_gamma", o.hpr_gamma, "HPR radius R = max|p| 10^gamma");
  v("zbuffer_scale", o.zbuffer_scale, "buffer / image resolution (0 = automatic)");
  v("zbuffer_cells_per_spacing", o.zbuffer_cells_per_spacing, "automatic scale: cells per point spacing");
  v("zbuffer_splat_px", o.zbuffer_splat_px, "[buffer px] splat radius");
  v("zbuffer_tolerance_m", o.zbuffer_tolerance_m, "[m] depth tolerance");
  v("zbuffer_tolerance_rel", o.zbuffer_tolerance_rel, "relative depth tolerance");
  v("max_incidence_deg", o.max_incidence_deg, "[deg] ignore more oblique views (90 = off)");
  v("back_face_culling", o.back_face_culling, "ignore views from behind the surface (normals oriented to the LiDAR)");
  v("back_face_tolerance", o.back_face_tolerance, "cosine: n.ray above this is back-facing");
  v("normals_outward", o.normals_outward, "the cleaned cloud's normals already point out of the surface");
  v("lambda1", o.lambda1, "weight of S1 = cos(angle to the optical axis)");
  v("lambda2", o.lambda2, "weight of S2 = exp(-(d - d0)^2 / 2 sigma^2)");
  v("ideal_distance_m", o.ideal_distance_m, "[m] d0");
  v("distance_sigma_m", o.distance_sigma_m, "[m] sigma");
  v("top_views", o.top_views, "views kept per point");
  v("incidence_weight_power", o.incidence_weight_power, "weight x cos(incidence)^p, 0 = paper");
  v("label_threshold", o.label_threshold, "crack_label = crack_prob >= this");
  v("normal_neighbours", o.normal_neighbours, "k for PCA normals");
}

/// Keyframe selection: an image is fused when it moved or turned enough since the last keyframe,
/// or when it shares too little of the cloud with it.
struct KeyframeOptions {
  bool enabled = true;
  double min_translation_m = 0.10;  ///< [m] camera centre moved at least this much
  double min_rotation_deg = 10.0;   ///< [deg] or turned at least this much
  /// [-] or the fraction of its in-frustum sample points also seen by the last keyframe is below this.
  double min_overlap = 0.7;
  std::size_t overlap_samples = 20000;  ///< [-] cloud points used for the frustum overlap

  void check() const;
};

/// The YAML keys of KeyframeOptions (core/field_visitor.h).
template <class V>
void visitFields(KeyframeOptions& o, V& v) {
  v("enabled", o.enabled, "false: every image is a keyframe");
  v("min_translation_m", o.min_translation_m, "[m] new keyframe after this much motion");
  v("min_rotation_deg", o.min_rotation_deg, "[deg] or this much turning");
  v("min_overlap", o.min_overlap, "or when the frustum overlap drops below this");
  v("overlap_samples", o.overlap_samples, "[points] cloud samples for the overlap");
}

}  // namespace crackscan::fusion
