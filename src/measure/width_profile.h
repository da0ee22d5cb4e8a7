#pragma once
// Sub-pixel crack width from a grey-level profile sampled across the crack.
//
// Model (area / "missing light" estimator): a crack of width w [px] whose interior reflects a
// fraction rho of the surrounding concrete removes w * (1 - rho) * B of light from the profile,
// where B is the local background level, whatever the blur (blur spreads the dip but keeps its
// area). So w = A / ((1 - rho) * B), A = sum over the dip of (background - intensity).
// Unlike edges from a binary mask, this is not quantised to whole pixels.
#include <string>
#include <vector>

namespace crackscan::measure {

struct WidthProfileOptions {
  double crack_reflectance = 0.1;  ///< rho: crack interior / background brightness [0,1)
  double dip_threshold = 0.5;      ///< dip region = samples deeper than this fraction of the deepest
  int dip_extension = 1;           ///< [samples] added on each side of the dip region
  double background_fraction = 0.3;  ///< outer share of samples on each side used for the background
  int centre_search = 5;           ///< [samples] the deepest point is searched this far from the centre
  void check() const;              ///< throws std::invalid_argument naming the field
};

struct WidthProfileResult {
  bool valid = false;        ///< false for unusable input (too short, non-finite, no background)
  bool detected = false;     ///< a dip darker than the background was found (else width 0)
  double width_px = 0;       ///< [px]
  double centre_px = 0;      ///< [samples] position of the deepest sample
  double background = 0;     ///< grey level at the centre
  double contrast = 0;       ///< deepest dip / background
  double dip_area = 0;       ///< [grey * px]
  std::string reason;        ///< why invalid
};

/// Profile: grey values at unit spacing across the crack, roughly centred on it.
WidthProfileResult estimateWidthFromProfile(const std::vector<double>& profile,
                                            const WidthProfileOptions& options = {});

/// A gauge-card measurement in the width-profiles CSV format (shared/data/width-profiles/README.md).
struct GaugeProfile {
  std::string file;
  double gauge_width_mm = 0;  ///< the card's reading ("width_m" column, in mm despite its name)
  double gauge_width_px = 0;
  double mm_per_px = 0;       ///< mean_res
  std::vector<double> intensities;
};

/// Throws std::runtime_error naming the file and the missing column or bad value.
GaugeProfile readGaugeProfileCsv(const std::string& path);

/// Error figures of width estimates against gauge readings (`crackscan width-profiles`).
struct WidthErrorStats {
  std::size_t profiles = 0;
  double mae_px = 0, mae_mm = 0;  ///< mean absolute error [px], [mm]
  double within_0_025mm = 0, within_0_05mm = 0, within_0_1mm = 0;  ///< share of |error| <= 0.025 / 0.05 / 0.1 mm
};
/// Absolute errors per profile, same length; throws std::invalid_argument when empty or unequal.
WidthErrorStats widthErrorStats(const std::vector<double>& abs_error_px, const std::vector<double>& abs_error_mm);

}  // namespace crackscan::measure
