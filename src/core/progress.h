#pragma once
// Progress reporting. Libraries take a ProgressCallback (no printing in libraries); the CLI and
// pipeline pass a ProgressBar that draws on stderr.
#include <chrono>
#include <cstddef>
#include <functional>
#include <string>

namespace crackscan {

/// Called with (done, total); total may be 0 when unknown.
using ProgressCallback = std::function<void(std::size_t done, std::size_t total)>;

class ProgressBar {
 public:
  /// Draws only when stderr is a terminal or `force` is set; otherwise prints at 10 % steps.
  explicit ProgressBar(std::string label, bool force = false);
  ~ProgressBar();
  void update(std::size_t done, std::size_t total);
  void finish();
  ProgressCallback callback();

 private:
  std::string label_;
  bool tty_;
  bool finished_ = false;
  int last_decile_ = -1;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace crackscan
