#pragma once
// Where a run's time and memory go (crackscan run --profile, docs/performance.md): process CPU
// time, peak resident memory per stage (sampled), and named sub-step timers that the libraries
// record into. Nothing here prints; the pipeline and the CLI do.
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace crackscan {

/// [s] user + system CPU time of the whole process (every thread), getrusage(RUSAGE_SELF).
double processCpuSeconds();
/// [bytes] peak resident set size of the process so far (VmHWM of /proc/self/status;
/// getrusage's ru_maxrss where /proc is absent).
std::size_t peakRssBytes();
/// [bytes] resident set size now (VmRSS); 0 where /proc is absent.
std::size_t currentRssBytes();

/// The peak resident memory of a stretch of work (a stage): a thread samples the resident size
/// every `period_ms`. The kernel's own peak (VmHWM) is not reset for this, so that
/// /usr/bin/time and a parent's wait4 still see the process peak. A peak shorter than the period
/// can be missed; peakBytes() also takes the resident size at the moment it is called.
class RssSampler {
 public:
  explicit RssSampler(int period_ms = 20);
  ~RssSampler();
  RssSampler(const RssSampler&) = delete;
  RssSampler& operator=(const RssSampler&) = delete;
  /// Starts a new stretch: its peak starts at the resident size now.
  void mark();
  /// [bytes] the largest resident size sampled since mark() (or construction).
  std::size_t peakBytes();

 private:
  void loop(int period_ms);
  std::mutex mutex_;
  std::condition_variable stop_cv_;
  bool stop_ = false;
  std::size_t peak_ = 0;
  std::thread thread_;
};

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
