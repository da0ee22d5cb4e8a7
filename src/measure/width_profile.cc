#include "measure/width_profile.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace crackscan::measure {
namespace {

double median(std::vector<double> v) {
  const std::size_t n = v.size();
  std::nth_element(v.begin(), v.begin() + n / 2, v.end());
  double m = v[n / 2];
  if (n % 2 == 0) {
    std::nth_element(v.begin(), v.begin() + n / 2 - 1, v.end());
    m = 0.5 * (m + v[n / 2 - 1]);
  }
  return m;
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  return out;
}

}  // namespace

void WidthProfileOptions::check() const {
  if (!(crack_reflectance >= 0 && crack_reflectance < 1))
    throw std::invalid_argument("WidthProfileOptions.crack_reflectance must be in [0,1)");
  if (!(dip_threshold > 0 && dip_threshold < 1))
    throw std::invalid_argument("WidthProfileOptions.dip_threshold must be in (0,1)");
  if (dip_extension < 0) throw std::invalid_argument("WidthProfileOptions.dip_extension must be >= 0");
  if (!(background_fraction > 0 && background_fraction <= 0.45))
    throw std::invalid_argument("WidthProfileOptions.background_fraction must be in (0,0.45]");
  if (centre_search < 0) throw std::invalid_argument("WidthProfileOptions.centre_search must be >= 0");
}

WidthProfileResult estimateWidthFromProfile(const std::vector<double>& y,
                                            const WidthProfileOptions& o) {
  o.check();
  WidthProfileResult r;
  const int n = static_cast<int>(y.size());
  if (n < 7) {
    r.reason = "profile has " + std::to_string(n) + " samples, need at least 7";
    return r;
  }
  for (double v : y)
    if (!std::isfinite(v)) {
      r.reason = "profile contains a non-finite value";
      return r;
    }
  // Background: a line through the medians of both outer parts (robust to texture spikes).
  const int k = std::max(3, static_cast<int>(n * o.background_fraction));
  const double left = median(std::vector<double>(y.begin(), y.begin() + k));
  const double right = median(std::vector<double>(y.end() - k, y.end()));
  const double slope = (right - left) / static_cast<double>(n - k);
  const double offset = left - slope * (k - 1) / 2.0;
  std::vector<double> dip(n);
  for (int i = 0; i < n; ++i) dip[i] = offset + slope * i - y[i];

  const int c = n / 2;
  int m = std::max(0, c - o.centre_search);
  for (int i = m; i <= std::min(n - 1, c + o.centre_search); ++i)
    if (dip[i] > dip[m]) m = i;
  r.centre_px = m;
  r.background = offset + slope * m;
  if (!(r.background > 0)) {
    r.reason = "background level is not positive";
    return r;
  }
  r.valid = true;
  if (!(dip[m] > 0)) {
    // Nothing darker than the background: the crack is below what this profile resolves.
    r.reason = "no dip darker than the background near the centre";
    return r;
  }
  r.detected = true;
  const double thr = o.dip_threshold * dip[m];
  int lo = m, hi = m;
  while (lo > 0 && dip[lo - 1] > thr) --lo;
  while (hi < n - 1 && dip[hi + 1] > thr) ++hi;
  lo = std::max(0, lo - o.dip_extension);
  hi = std::min(n - 1, hi + o.dip_extension);
  double area = 0;
  for (int i = lo; i <= hi; ++i) area += dip[i];
  r.dip_area = area;
  r.contrast = dip[m] / r.background;
  r.width_px = std::max(0.0, area / ((1.0 - o.crack_reflectance) * r.background));
  return r;
}

GaugeProfile readGaugeProfileCsv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::string header, values, label, samples;
  std::getline(f, header);
  std::getline(f, values);
  std::getline(f, label);
  std::getline(f, samples);
  const auto names = splitCsv(header);
  const auto cells = splitCsv(values);
  if (names.size() != cells.size())
    throw std::runtime_error(path + ": header has " + std::to_string(names.size()) +
                             " columns but the value line has " + std::to_string(cells.size()));
  auto column = [&](const std::string& name) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) {
        try {
          return std::stod(cells[i]);
        } catch (const std::exception&) {
          throw std::runtime_error(path + ": column '" + name + "' has a bad value '" + cells[i] + "'");
        }
      }
    throw std::runtime_error(path + ": missing column '" + name + "'");
  };
  GaugeProfile g;
  g.file = path;
  g.gauge_width_mm = column("width_m");
  g.mm_per_px = column("mean_res");
  g.gauge_width_px = column("width_px");
  if (label.rfind("intensities", 0) != 0)
    throw std::runtime_error(path + ": line 3 should be 'intensities', got '" + label + "'");
  for (const auto& s : splitCsv(samples)) {
    if (s.empty()) continue;
    try {
      g.intensities.push_back(std::stod(s));
    } catch (const std::exception&) {
      throw std::runtime_error(path + ": bad intensity value '" + s + "'");
    }
  }
  if (g.intensities.empty()) throw std::runtime_error(path + ": no intensity samples on line 4");
  if (!(g.mm_per_px > 0)) throw std::runtime_error(path + ": mean_res must be positive");
  return g;
}

WidthErrorStats widthErrorStats(const std::vector<double>& abs_error_px, const std::vector<double>& abs_error_mm) {
  if (abs_error_mm.empty() || abs_error_px.size() != abs_error_mm.size())
    throw std::invalid_argument("widthErrorStats: need equally many (> 0) px and mm errors");
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  auto share = [&](double t) {
    return static_cast<double>(std::count_if(abs_error_mm.begin(), abs_error_mm.end(), [&](double e) { return e <= t; })) /
           static_cast<double>(abs_error_mm.size());
  };
  WidthErrorStats r;
  r.profiles = abs_error_mm.size();
  r.mae_px = mean(abs_error_px);
  r.mae_mm = mean(abs_error_mm);
  r.within_0_025mm = share(0.025);
  r.within_0_05mm = share(0.05);
  r.within_0_1mm = share(0.1);
  return r;
}

}  // namespace crackscan::measure
