#pragma once
// Extends crack masks along the dark ridge beyond their ends (crack tails).
//
// Why: the base network misses the thin ends of cracks (on the simulated walkway, every part
// narrower than about 0.35 mm, 0.7 px at the network's half resolution, even though a person
// sees the line), while it finds the wider middle. From each end of a mask component the ridge
// is followed step by step: the next point is the darkest one a step ahead within a small turn,
// kept while it is darker than the background on both sides (a line, not an edge). Classic
// ridge tracking. Unlike the classic refiner's growth it has no band limit around the mask, and
// it judges a line by its two sides rather than by a median background.
#include <opencv2/core.hpp>

namespace crackscan::refine {

struct RidgeTrackOptions {
  double smoothing_px = 0.8;    ///< [px] Gaussian sigma of the grey image before sampling
  double step_px = 2.0;         ///< [px] tracking step
  double max_turn_deg = 20.0;   ///< [deg] largest turn per step (searched in 5 deg increments)
  double side_px = 3.0;         ///< [px] background samples at side_px and side_px + 1 on each side
  double min_contrast = 0.08;   ///< (background - centre) / background, mean over `window` steps
  int window = 4;               ///< steps of the running contrast mean
  int max_misses = 3;           ///< consecutive weak steps bridged before the track stops
  double max_length_px = 3000;  ///< [px] longest extension from one end
  double end_window_px = 20;    ///< [px] mask pixels this close to an end give its direction
  int min_component_px = 30;    ///< smaller mask components are not extended
  int line_width_px = 1;        ///< [px] width the tracks are drawn with
  void check() const;           ///< throws std::invalid_argument naming the field
};

/// The YAML keys of RidgeTrackOptions (core/field_visitor.h).
template <class V>
void visitFields(RidgeTrackOptions& o, V& v) {
  v("step_px", o.step_px, "[px] tracking step");
  v("max_turn_deg", o.max_turn_deg, "[deg] largest turn per step");
  v("side_px", o.side_px, "[px] background samples this far on each side");
  v("min_contrast", o.min_contrast, "(background - centre) / background over the last steps");
  v("max_misses", o.max_misses, "weak steps bridged before a track stops");
  v("max_length_px", o.max_length_px, "[px] longest extension from one end");
}

struct RidgeTrackResult {
  cv::Mat added;           ///< CV_8U 0/255: the track pixels not already in the mask
  int ends = 0;            ///< component ends tried
  int extended = 0;        ///< ends with an accepted extension
  double length_px = 0;    ///< total accepted track length [px]
};

/// `mask`: CV_8U (non-zero = crack); `image`: BGR or grey, 8U, the mask's size. Throws
/// std::invalid_argument for empty or mismatched inputs.
RidgeTrackResult extendAlongRidges(const cv::Mat& mask, const cv::Mat& image, const RidgeTrackOptions& opt = {});

}  // namespace crackscan::refine
