#pragma once
// How well a cost constrains each of the 6 pose axes around its minimum, from two signs:
// - the agreement of independent searches: the spread per axis of the multi-start results that
//   end at about the best cost. An axis on which they disagree by more than the tolerance is not
//   observed (a flat valley leaves each search wherever it stopped).
// - the agreement of the data with itself: the minima of the cost on subsets of the data (every
//   other frame) must lie within the tolerance of the optimum. On a simulated slab all starts
//   agreed on a minimum 2.5 deg / 47 mm from the truth, at a lower cost than the truth's: a
//   minimum the scene's look biases, which only other views reveal.
// - the local shape: a full quadratic f(u) = c + g'u + u'Hu/2 fitted by least squares to cost
//   samples in a box around the optimum; with the fit's residual sigma as the cost's own
//   bumpiness, the resolution of axis i is the offset at which the cost, minimised over the other
//   five axes, rises by `noise_factor` sigmas: delta_i = sqrt(2 k sigma (H^-1)_ii). Directions of
//   zero or negative curvature give an infinite resolution; correlated axes (a rotation that a
//   translation mimics when all structure lies at one depth) get the resolution of their valley.
// The verdict is the agreement; the resolution is reported beside it (and is part of the verdict
// with require_curvature). On the simulated walkway the NID's basin along the optical axis and
// about it is broad and shallow at its bottom (no rise beyond the fit's residual within
// +-3 cm), yet four searches from 1 deg / 3 cm apart ended within 0.8 mm of each other and
// 2.4 mm of the truth: the agreement is the sharper test there.
#include <array>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/pose.h"

namespace crackscan::calib {

struct ObservabilityOptions {
  int samples = 120;                     ///< random cost samples in the box (plus 24 on the axes)
  double box_rotation_deg = 1.0;         ///< [deg] half-width of the sampling box, rotation axes
  double box_translation_m = 0.03;       ///< [m] half-width, translation axes
  int scales = 3;                        ///< the box is halved up to scales-1 times (observability.cc)
  double noise_factor = 2.0;             ///< k: a rise of k residual sigmas tells two poses apart
  double tolerance_rotation_deg = 0.1;   ///< [deg] starts agreeing within this (and a cost that rises) : observed
  double tolerance_translation_m = 0.003;  ///< [m]
  int min_agreeing_starts = 2;           ///< fewer agreeing starts: no axis is observed
  /// The starts must agree within this fraction of the tolerance: starts from the same basin
  /// agree more closely than their common minimum is right (on a simulated slab four starts
  /// agreed within 0.12 deg / 3.0 mm on a minimum 2.5 deg / 47 mm off; on the walkway within
  /// 0.03 deg / 0.9 mm, 0.4 mm from the truth). The split halves use the whole tolerance (each
  /// has half the data).
  double start_agreement_factor = 0.5;
  /// false: an axis counts as observed only when every axis passes (the pose is observed as a
  /// whole or not at all). Holding correlated axes at the guess moves the optimum of the others:
  /// on a simulated slab tz alone passed while the other five were held, and was 10 mm off.
  bool per_axis = false;
  bool require_curvature = false;        ///< also require a finite resolution (the cost rises inside the box)
  /// Multi-start results whose cost is within this many residual sigmas (at least
  /// min_agreement_band) of the best take part in the agreement.
  double agreement_sigmas = 3.0;
  double min_agreement_band = 0.002;
  std::uint64_t seed = 11;               ///< sample positions
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

struct AxisObservability {
  std::string name;         ///< "rx" "ry" "rz" [deg] / "tx" "ty" "tz" [m], camera frame
  double resolution = 0;    ///< [deg] or [m]; +inf where the cost does not rise inside the box
  double start_spread = 0;  ///< [deg] or [m] max - min over the agreeing multi-start results
  double subset_spread = 0; ///< [deg] or [m] max - min over the optimum and the data-subset results
  bool passed = false;       ///< this axis's own tests passed
  bool observed = false;     ///< passed, and (unless per_axis) every other axis passed too
};

struct Observability {
  std::array<AxisObservability, 6> axes;
  double fit_residual = 0;  ///< residual sigma of the quadratic fit in the full box (cost units)
  int agreeing_starts = 0;  ///< multi-start results inside the agreement band
  int evaluations = 0;
  bool allObserved() const;
  /// "rx ry tz" style list of the axes not observed ("" when all are).
  std::string unobservedAxes() const;
};

/// Axis coordinates of T relative to T_base: T = T_base * [expSO3(w), t], returned as
/// [w (deg), t (m)] (camera frame of T_base).
Eigen::Matrix<double, 6, 1> axisCoordinates(const Pose& T_base, const Pose& T);
/// Inverse of axisCoordinates.
Pose poseFromAxisCoordinates(const Pose& T_base, const Eigen::Matrix<double, 6, 1>& x);

/// `cost` is sampled at poses around T_optimum; `starts` are the multi-start results with their
/// costs; `subsets` the minima of the cost on subsets of the data (split halves), which must
/// agree with T_optimum within the tolerance too. Throws std::invalid_argument for bad options.
Observability assessObservability(const std::function<double(const Pose&)>& cost, const Pose& T_optimum,
                                  const std::vector<std::pair<Pose, double>>& starts,
                                  const ObservabilityOptions& options = {}, const std::vector<Pose>& subsets = {});

}  // namespace crackscan::calib
