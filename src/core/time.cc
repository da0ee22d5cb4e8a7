#include "core/time.h"

#include <cstdio>

namespace crackscan {

std::string formatStampSeconds6(TimeNs t) {
  // Round to microseconds, then print integer parts so no double rounding creeps in.
  const TimeNs us = (t >= 0 ? t + 500 : t - 500) / 1000;
  const long long sec = us / 1'000'000;
  const long long frac = us % 1'000'000;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%lld.%06lld", sec, frac < 0 ? -frac : frac);
  return buf;
}

}  // namespace crackscan
