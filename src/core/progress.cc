#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace crackscan {

ProgressBar::ProgressBar(std::string label, bool force)
    : label_(std::move(label)), tty_(force || ::isatty(STDERR_FILENO)),
      start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(std::size_t done, std::size_t total) {
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double frac = total ? static_cast<double>(done) / static_cast<double>(total) : 0.0;
  if (tty_) {
    if (done != total && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    const int width = 30;
    const int filled = static_cast<int>(frac * width);
    std::string bar(filled, '#');
    bar.resize(width, '-');
    const double eta = frac > 0 ? elapsed * (1 - frac) / frac : 0;
    std::fprintf(stderr, "\r%-18s [%s] %zu/%zu  %.0fs elapsed, ~%.0fs left ", label_.c_str(),
                 bar.c_str(), done, total, elapsed, eta);
    std::fflush(stderr);
  } else {
    const int decile = static_cast<int>(frac * 10);
    if (decile == last_decile_) return;
    last_decile_ = decile;
    std::fprintf(stderr, "%s: %d%% (%zu/%zu, %.1fs)\n", label_.c_str(), decile * 10, done, total,
                 elapsed);
  }
}

void ProgressBar::finish() {
  if (finished_) return;
  finished_ = true;
  if (tty_) std::fprintf(stderr, "\n");
}

ProgressCallback ProgressBar::callback() {
  return [this](std::size_t d, std::size_t t) { update(d, t); };
}

}  // namespace crackscan
