#include "lio/gt_frame.h"

#include <filesystem>
#include <stdexcept>

#include "io/tum.h"
#include "lio/trajectory_eval.h"

namespace crackscan::lio {

Pose gtFromEstFrame(const std::string& est_tum, const std::string& gt_dir, const std::string& align) {
  if (align != "first" && align != "se3")
    throw std::invalid_argument("--align must be first or se3, got '" + align + "'");
  const Trajectory est = io::readTum(est_tum);
  const std::string gt_path = (std::filesystem::path(gt_dir) / "gt_body.tum").string();
  const Trajectory truth = io::readTum(gt_path);
  if (est.empty()) throw std::runtime_error(est_tum + ": empty trajectory");
  if (align == "first" && !truth.contains(est.startTime()))
    throw std::runtime_error(est_tum + ": first pose lies outside " + gt_path);
  return relateFrames(est, truth, align);
}

}  // namespace crackscan::lio
