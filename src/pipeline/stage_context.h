#pragma once
// What a stage's run function gets: the run's inputs and options, the calibration, its folder,
// the manifest of the stages before it, its own record, and warn().
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include <algorithm>
#include <deque>
#include <functional>
#include <future>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/output_frame.h"
#include "core/pose.h"
#include "pipeline/options.h"
#include "pipeline/pipeline.h"
#include "pipeline/stages.h"

namespace crackscan::pipeline {

struct StageContext {
  const StageDef& stage;
  const RunInputs& inputs;
  const PipelineOptions& options;
  const Calibration& calibration;  ///< --calib as loaded
  const Manifest& manifest;        ///< the stages before this one (this run or resumed)
  StageRecord& record;             ///< status ("done" preset) and summary; outputs come from the row
  RunResult& result;               ///< summary (report) and warnings
  std::function<std::vector<StageTiming>()> timings;  ///< the stages so far (the report shows them)

  const std::string& outDir() const { return inputs.out_dir; }
  /// <out>/<rel>.
  std::string path(const std::string& rel) const;
  /// Path of a file of this or an earlier stage, "<stage>/<file>" (stage_table.h).
  std::string file(const std::string& ref) const;
  /// <out>/<this stage's folder>/<name> (the folder exists and was emptied).
  std::string own(const std::string& name) const;
  /// The odometry stage's T_world_imu.
  Trajectory trajectory() const;
  /// The export frame (--frame, else world) and the first keyframe's camera (03-keyframes), for
  /// the frame statements of the outputs (core/output_frame.h).
  RunFrames frames() const;
  /// Logs and collects a warning (report, timings.json).
  void warn(const std::string& w) const;
};

/// Fast PNG (level 1): full-resolution images and maps at the default level took about a second each.
const std::vector<int>& fastPng();
/// Uncompressed TIFF, for the 12 MP keyframes: a twentieth of PNG level 1's time to write and a
/// quarter to read; PNG compressed them only to a third (concrete texture is noise to deflate).
const std::vector<int>& rawTiff();
cv::Mat readImageOrThrow(const std::string& path, int flags);
/// Encodes `image` by the extension of `path` and writes it atomically (core/atomic_file.h):
/// throws naming the file when it cannot be encoded or written (disk full), never leaves half a file.
void writeImage(const std::string& path, const cv::Mat& image, const std::vector<int>& params = {});
nlohmann::json readJson(const std::string& path);

/// writeImage on a worker thread, so that encoding overlaps the stage's next image (PNG encoding
/// of a 12 MP keyframe takes a quarter of a second on one core). At most `max_pending` writes
/// wait; a write's exception comes out of the next write() or of finish(). The destructor waits
/// for the pending writes (and drops their errors: call finish() to see them).
class AsyncImageWriter {
 public:
  explicit AsyncImageWriter(std::size_t max_pending = 2) : max_pending_(std::max<std::size_t>(1, max_pending)) {}
  ~AsyncImageWriter();
  AsyncImageWriter(const AsyncImageWriter&) = delete;
  AsyncImageWriter& operator=(const AsyncImageWriter&) = delete;
  /// `image` is shared, not copied: the caller must not write into its pixels afterwards.
  void write(const std::string& path, const cv::Mat& image, const std::vector<int>& params = {});
  /// Waits for every pending write; rethrows the first failure.
  void finish();

 private:
  std::size_t max_pending_;
  std::deque<std::future<void>> pending_;
};

}  // namespace crackscan::pipeline
