#pragma once
// Normalised information distance between two signals from a soft-binned joint histogram:
//   NID(X,Y) = (H(X,Y) - I(X;Y)) / H(X,Y),  I = H(X) + H(Y) - H(X,Y)
// (Stewart & Newman, "Laps: localisation using appearance of prior structure"; Koide et al.,
// "General, single-shot, target-less, and automatic LiDAR-camera extrinsic calibration").
// 0 = one signal determines the other, 1 = independent.
#include <vector>

namespace crackscan::calib {

struct NidOptions {
  int bins = 32;              ///< histogram bins per signal
  bool soft_binning = true;   ///< linear (first-order B-spline) weights on the two nearest bins
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// Joint histogram of values in [0, 1] (clamped); accumulate, then read nid().
class JointHistogram {
 public:
  explicit JointHistogram(const NidOptions& options = {});
  void add(double x, double y, double weight = 1.0);
  void clear();
  double totalWeight() const { return total_; }
  /// NID of the accumulated samples; 1 when the joint entropy is zero or nothing was added.
  double nid() const;
  /// Mutual information I(X;Y) [nats].
  double mutualInformation() const;

 private:
  void entropies(double& hx, double& hy, double& hxy) const;
  NidOptions opt_;
  std::vector<double> joint_;  // bins x bins, row = x
  double total_ = 0;
};

/// NID of paired samples x[i], y[i] in [0, 1]; throws std::invalid_argument for unequal sizes.
double normalizedInformationDistance(const std::vector<double>& x, const std::vector<double>& y,
                                     const NidOptions& options = {});

}  // namespace crackscan::calib
