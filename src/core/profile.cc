#include "core/profile.h"

#include <sys/resource.h>

#include <algorithm>
#include <fstream>
#include <sstream>

namespace crackscan {
namespace {

/// The "<key>: <n> kB" line of /proc/self/status in bytes; 0 when absent.
std::size_t procStatusBytes(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  const std::string k = std::string(key) + ":";
  while (std::getline(f, line))
    if (line.compare(0, k.size(), k) == 0) {
      std::istringstream s(line.substr(k.size()));
      std::size_t kb = 0;
      s >> kb;
      return kb * 1024;
    }
  return 0;
}

}  // namespace

double processCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

std::size_t peakRssBytes() {
  if (const std::size_t hwm = procStatusBytes("VmHWM")) return hwm;
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<std::size_t>(u.ru_maxrss) * 1024;
}

std::size_t currentRssBytes() { return procStatusBytes("VmRSS"); }

RssSampler::RssSampler(int period_ms) : peak_(currentRssBytes()) {
  thread_ = std::thread([this, period_ms] { loop(period_ms); });
}

RssSampler::~RssSampler() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  thread_.join();
}

void RssSampler::loop(int period_ms) {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stop_) {
    lock.unlock();
    const std::size_t rss = currentRssBytes();
    lock.lock();
    peak_ = std::max(peak_, rss);
    stop_cv_.wait_for(lock, std::chrono::milliseconds(period_ms), [this] { return stop_; });
  }
}

void RssSampler::mark() {
  const std::size_t rss = currentRssBytes();
  std::lock_guard<std::mutex> lock(mutex_);
  peak_ = rss;
}

std::size_t RssSampler::peakBytes() {
  const std::size_t rss = currentRssBytes();
  std::lock_guard<std::mutex> lock(mutex_);
  peak_ = std::max(peak_, rss);
  return peak_;
}

StepProfile& StepProfile::global() {
  static StepProfile p;
  return p;
}

void StepProfile::enable(bool on) { enabled_ = on; }

void StepProfile::add(const std::string& name, double wall_s, double cpu_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& e : entries_)
    if (e.name == name) {
      e.wall_s += wall_s;
      e.cpu_s += cpu_s;
      ++e.calls;
      return;
    }
  entries_.push_back({name, wall_s, cpu_s, 1});
}

std::vector<StepProfile::Entry> StepProfile::entries() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_;
}

void StepProfile::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  entries_.clear();
}

ScopedStep::ScopedStep(const char* name) : name_(name), on_(StepProfile::global().enabled()) {
  if (!on_) return;
  t0_ = std::chrono::steady_clock::now();
  cpu0_ = processCpuSeconds();
}

ScopedStep::~ScopedStep() {
  if (!on_) return;
  StepProfile::global().add(name_, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count(),
                            processCpuSeconds() - cpu0_);
}

}  // namespace crackscan
