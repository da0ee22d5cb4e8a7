#pragma once
// Where a run's time and memory go (crackscan run --profile, docs/performance.md): process CPU
// time, peak resident memory with a reset between stages, and named sub-step timers that the
// libraries record into. Nothing here prints; the pipeline and the CLI do.
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>
#include <vector>

namespace crackscan {

/// [s] user + system CPU time of the whole process (every thread), getrusage(RUSAGE_SELF).
double processCpuSeconds();
/// [bytes] peak resident set size since the start or the last resetPeakRss() (VmHWM of
/// /proc/self/status; getrusage's ru_maxrss where /proc is absent).
std::size_t peakRssBytes();
/// [bytes] resident set size now (VmRSS); 0 where /proc is absent.
std::size_t currentRssBytes();
/// Resets the peak to the current resident size (Linux: "5" into /proc/self/clear_refs), so
/// that each stage's own peak can be read. False where the kernel does not allow it: the peak
/// then stays the process peak so far.
bool resetPeakRss();

/// Wall and CPU seconds accumulated per named sub-step ("cleaning/mls"), across threads. Off
/// unless enabled: a ScopedStep then costs one flag test.
class StepProfile {
 public:
  struct Entry {
    std::string name;
    double wall_s = 0;  ///< [s] summed over calls
    double cpu_s = 0;   ///< [s] process CPU while the step ran (other threads' work included)
    std::size_t calls = 0;
  };
  /// The process-wide profile the pipeline enables for --profile.
  static StepProfile& global();
  void enable(bool on);
  bool enabled() const { return enabled_; }
  void add(const std::string& name, double wall_s, double cpu_s);
  /// In the order the steps were first recorded.
  std::vector<Entry> entries() const;
  void clear();

 private:
  bool enabled_ = false;
  mutable std::mutex mutex_;
  std::vector<Entry> entries_;
};

/// Records the time from construction to destruction as one call of `name` in the global
/// profile (when it is enabled). `name` must outlive the object (a string literal).
class ScopedStep {
 public:
  explicit ScopedStep(const char* name);
  ~ScopedStep();
  ScopedStep(const ScopedStep&) = delete;
  ScopedStep& operator=(const ScopedStep&) = delete;

 private:
  const char* name_;
  bool on_;
  std::chrono::steady_clock::time_point t0_;
  double cpu0_ = 0;
};

}  // namespace crackscan
