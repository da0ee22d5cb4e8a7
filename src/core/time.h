#pragma once
// Time stamps: signed 64-bit nanoseconds since the Unix epoch (or since the recording start for
// simulated data). All of crackscan uses TimeNs; seconds appear only at file-format boundaries.
#include <cmath>
#include <cstdint>
#include <string>

namespace crackscan {

using TimeNs = std::int64_t;

constexpr TimeNs kNsPerSecond = 1'000'000'000LL;

inline double toSeconds(TimeNs t) { return static_cast<double>(t) * 1e-9; }

/// Rounds to the nearest nanosecond; keeps full precision for absolute stamps (~1.7e9 s).
inline TimeNs fromSeconds(double s) {
  const double whole = std::floor(s);
  const double frac = s - whole;
  return static_cast<TimeNs>(whole) * kNsPerSecond + static_cast<TimeNs>(std::llround(frac * 1e9));
}

inline TimeNs fromSecNsec(std::int64_t sec, std::int64_t nsec) { return sec * kNsPerSecond + nsec; }

/// "<seconds>.<6 decimals>" as the reference extractor names images.
std::string formatStampSeconds6(TimeNs t);

}  // namespace crackscan
