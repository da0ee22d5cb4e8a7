#pragma once
// The sRGB transfer curve (IEC 61966-2-1) between linear light and encoded values, both on [0, 1].
#include <cmath>

namespace crackscan {

inline double linearToSrgb(double x) { return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055; }

inline double srgbToLinear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

}  // namespace crackscan
