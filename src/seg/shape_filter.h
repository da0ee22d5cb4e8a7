#pragma once
// Non-crack shapes in a crack mask.
// - Straight lines: formwork joints, saw cuts, plank edges and cable shadows are thin, dark and
//   straight over long runs, often broken into pieces; cracks meander. A line is a Hough line with
//   enough collinear mask centreline (after a least-squares refit); components lying on it are
//   removed, and of components that only cross it, the part in its width band.
// - Compact blobs: pores, bug holes and stains are about as long as they are wide; a crack is
//   many times longer than wide. Components whose centreline is shorter than `min_elongation`
//   times their largest width are removed.
#include <opencv2/core.hpp>

namespace crackscan::seg {

struct ShapeFilterOptions {
  double min_length_fraction = 0.3;   ///< collinear centreline needed, fraction of the shorter side
  double min_length_px = 96;          ///< and never less than this [px]
  double max_deviation_px = 1.5;      ///< centreline pixels this close to the line are on it [px]
  double component_fraction = 0.8;    ///< a component this much on a line is removed whole
  double min_piece_px = 32;           ///< else its on-line centreline must be this long [px]
  double angle_step_deg = 0.25;       ///< Hough angle resolution [deg]
  int max_lines = 32;                 ///< strongest lines examined per image
  double max_half_width_px = 4.0;     ///< wider lines are smooth wide cracks, not joints [px]
  bool lines = true;                  ///< remove straight lines
  bool blobs = true;                  ///< remove compact blobs
  double min_elongation = 3.0;        ///< centreline length / largest width of a kept component
  void check() const;
};

struct ShapeFilterResult {
  cv::Mat mask;     ///< filtered mask (0/255, CV_8U)
  cv::Mat removed;  ///< pixels taken out (0/255, CV_8U)
  int lines = 0;    ///< straight lines found
  int blobs = 0;    ///< compact components removed
};

/// `opt` with its pixel sizes (lengths, deviation, piece, half-width) multiplied by `factor` (> 0),
/// for a mask at `factor` x the resolution the options were chosen for.
ShapeFilterOptions scaledShapeFilterOptions(ShapeFilterOptions opt, double factor);

/// Removes straight lines and compact blobs from a binary mask (non-zero = crack, CV_8U). Throws
/// std::invalid_argument on an empty or non-8-bit mask.
ShapeFilterResult filterCrackShapes(const cv::Mat& mask, const ShapeFilterOptions& opt = {});

}  // namespace crackscan::seg
