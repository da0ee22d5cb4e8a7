#include "fusion/semantic_eval.h"

#include <nlohmann/json.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "core/voxel_key.h"
#include "fusion/normals.h"

namespace crackscan::fusion {
namespace {

Vec3 readVec(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) throw std::runtime_error(where + ": expected [x, y, z]");
  return Vec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
}

std::string className(double lo, double hi) {
  std::ostringstream os;
  os << "[" << lo << ", ";
  if (std::isinf(hi))
    os << "inf";
  else
    os << hi;
  os << ") mm";
  return os.str();
}

struct Segment {
  const GtCrack* crack;
  std::size_t i;  // points[i] -> points[i + 1]
};

}  // namespace

std::vector<GtCrack> readGtCracks(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open ground-truth cracks");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!j.contains("cracks") || !j["cracks"].is_array()) throw std::runtime_error(path + ": no 'cracks' array");
  std::vector<GtCrack> out;
  for (std::size_t c = 0; c < j["cracks"].size(); ++c) {
    const auto& jc = j["cracks"][c];
    const std::string where = path + ": cracks[" + std::to_string(c) + "]";
    try {
      GtCrack g;
      g.id = jc.value("id", static_cast<int>(c));
      g.name = jc.value("name", std::string());
      for (std::size_t k = 0; k < jc.at("polyline").size(); ++k) {
        const auto& p = jc["polyline"][k];
        const std::string pw = where + ".polyline[" + std::to_string(k) + "]";
        g.points.push_back(readVec(p.at("p"), pw + ".p"));
        g.normals.push_back(p.contains("n") ? readVec(p["n"], pw + ".n") : Vec3::Zero());
        g.width_mm.push_back(p.at("width_mm").get<double>());
      }
      out.push_back(std::move(g));
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(where + ": " + e.what());
    }
  }
  return out;
}

void SemanticEvalOptions::check() const {
  auto req = [](bool ok, const char* f, const char* why) {
    if (!ok) throw std::invalid_argument(std::string("SemanticEvalOptions.") + f + ": " + why);
  };
  req(tolerance_m >= 0, "tolerance_m", "must not be negative");
  req(normal_tolerance_m > 0, "normal_tolerance_m", "must be positive");
  req(class_radius_m > 0, "class_radius_m", "must be positive");
  req(resolvable_factor > 0, "resolvable_factor", "must be positive");
  req(std::is_sorted(width_edges_mm.begin(), width_edges_mm.end()), "width_edges_mm", "must be increasing");
}

PointGroundTruth crackGroundTruth(const std::vector<Eigen::Vector3f>& xyz, const std::vector<GtCrack>& cracks,
                                  const SemanticEvalOptions& o) {
  o.check();
  const std::size_t n = xyz.size();
  PointGroundTruth gt;
  gt.is_crack.assign(n, 0);
  gt.nearest_width_mm.assign(n, std::numeric_limits<float>::quiet_NaN());
  gt.distance_m.assign(n, std::numeric_limits<float>::infinity());
  double max_half_w = 0;
  for (const auto& c : cracks)
    for (double w : c.width_mm) max_half_w = std::max(max_half_w, 0.5e-3 * w);
  const double reach = std::max({o.class_radius_m, max_half_w + o.tolerance_m, o.normal_tolerance_m});
  const double cell = std::max(0.005, reach);
  auto ci = [&](double v) { return voxelIndex(v, cell); };
  auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) { return packVoxelKey(x, y, z); };
  std::unordered_map<std::int64_t, std::vector<Segment>> grid;
  for (const auto& c : cracks) {
    for (std::size_t i = 0; i + 1 < c.points.size(); ++i) {
      const Vec3 lo = c.points[i].cwiseMin(c.points[i + 1]).array() - reach;
      const Vec3 hi = c.points[i].cwiseMax(c.points[i + 1]).array() + reach;
      for (auto x = ci(lo.x()); x <= ci(hi.x()); ++x)
        for (auto y = ci(lo.y()); y <= ci(hi.y()); ++y)
          for (auto z = ci(lo.z()); z <= ci(hi.z()); ++z) grid[key(x, y, z)].push_back({&c, i});
    }
    if (c.points.size() == 1) grid[key(ci(c.points[0].x()), ci(c.points[0].y()), ci(c.points[0].z()))].push_back({&c, 0});
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t k = r.begin(); k != r.end(); ++k) {
      const Vec3 p = xyz[k].cast<double>();
      const auto it = grid.find(key(ci(p.x()), ci(p.y()), ci(p.z())));
      if (it == grid.end()) continue;
      // The nearest segment in 3D decides: near an edge a point on one face can lie within the
      // normal tolerance of the other face's segment, whose in-plane distance would then ignore
      // how far the crack has meandered on this face.
      double best = std::numeric_limits<double>::infinity(), best_w = 0, best_3d = best;
      bool inside = false;
      for (const Segment& s : it->second) {
        const GtCrack& c = *s.crack;
        const std::size_t j = std::min(s.i + 1, c.points.size() - 1);
        const Vec3 a = c.points[s.i], ab = c.points[j] - a;
        const double len2 = ab.squaredNorm();
        const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
        const Vec3 d = p - (a + t * ab);
        Vec3 nrm = (1 - t) * c.normals[s.i] + t * c.normals[j];
        double dn = 0, dt = d.norm();
        if (nrm.squaredNorm() > 0) {
          nrm.normalize();
          dn = std::abs(d.dot(nrm));
          dt = (d - d.dot(nrm) * nrm).norm();
        }
        if (dn > o.normal_tolerance_m) continue;
        const double w = (1 - t) * c.width_mm[s.i] + t * c.width_mm[j];
        const double d3 = d.norm();
        if (d3 < best_3d) {
          best_3d = d3;
          best = dt;
          best_w = w;
          inside = dt < 0.5e-3 * w + o.tolerance_m;
        }
      }
      gt.is_crack[k] = inside ? 1 : 0;
      if (best <= o.class_radius_m) {
        gt.distance_m[k] = static_cast<float>(best);
        gt.nearest_width_mm[k] = static_cast<float>(best_w);
      }
    }
  });
  return gt;
}

void BinaryMetrics::finalize() {
  precision = (tp + fp) > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fp) : 0.0;
  recall = (tp + fn) > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fn) : 0.0;
  iou = (tp + fp + fn) > 0 ? static_cast<double>(tp) / static_cast<double>(tp + fp + fn) : 0.0;
}

SemanticMetrics evaluateSemantic(const std::vector<std::uint8_t>& pred, const std::vector<std::uint16_t>& view_count,
                                 const PointGroundTruth& gt, const SemanticEvalOptions& o,
                                 const std::vector<float>& spacing) {
  o.check();
  const std::size_t n = pred.size();
  if (!spacing.empty() && spacing.size() != n)
    throw std::invalid_argument("evaluateSemantic: " + std::to_string(spacing.size()) + " spacings for " +
                                std::to_string(n) + " points");
  if (gt.is_crack.size() != n || (!view_count.empty() && view_count.size() != n))
    throw std::invalid_argument("evaluateSemantic: " + std::to_string(n) + " predictions but " +
                                std::to_string(gt.is_crack.size()) + " ground-truth points and " +
                                std::to_string(view_count.size()) + " view counts");
  SemanticMetrics m;
  m.points = n;
  std::vector<double> edges{0.0};
  for (double e : o.width_edges_mm) edges.push_back(e);
  edges.push_back(std::numeric_limits<double>::infinity());
  for (std::size_t c = 0; c + 1 < edges.size(); ++c) {
    WidthClassMetrics w;
    w.lo_mm = edges[c];
    w.hi_mm = edges[c + 1];
    w.name = className(edges[c], edges[c + 1]);
    m.by_width.push_back(w);
  }
  WidthClassMetrics none;
  none.name = "none";
  none.lo_mm = none.hi_mm = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::vector<float>> class_spacing(m.by_width.size() + 1);
  std::vector<float> near_spacing;
  auto classIndex = [&](float w) -> std::size_t {
    if (!std::isfinite(w)) return m.by_width.size();
    for (std::size_t c = 0; c < m.by_width.size(); ++c)
      if (w >= m.by_width[c].lo_mm && w < m.by_width[c].hi_mm) return c;
    return m.by_width.size() - 1;
  };
  auto classOf = [&](float w) -> WidthClassMetrics& {
    if (!std::isfinite(w)) return none;
    for (auto& c : m.by_width)
      if (w >= c.lo_mm && w < c.hi_mm) return c;
    return m.by_width.back();
  };
  for (std::size_t i = 0; i < n; ++i) {
    const bool obs = view_count.empty() || view_count[i] > 0;
    if (o.observed_only && !obs) continue;
    const bool p = pred[i] != 0 && obs, g = gt.is_crack[i] != 0;
    m.observed += obs;
    m.gt_crack_points += g;
    m.predicted_crack_points += p;
    BinaryMetrics* sets[2] = {&m.all, obs ? &m.observed_only : nullptr};
    for (BinaryMetrics* b : sets) {
      if (!b) continue;
      if (p && g) ++b->tp;
      else if (p) ++b->fp;
      else if (g) ++b->fn;
      else ++b->tn;
    }
    if (g || p) {
      WidthClassMetrics& c = classOf(gt.nearest_width_mm[i]);
      if (g) ++c.gt_points;
      if (p && g) ++c.m.tp;
      else if (p) ++c.m.fp;
      else ++c.m.fn;
    }
    if (!spacing.empty() && std::isfinite(spacing[i]) && std::isfinite(gt.nearest_width_mm[i])) {
      near_spacing.push_back(spacing[i]);
      const bool resolvable = 1e-3 * gt.nearest_width_mm[i] >= o.resolvable_factor * spacing[i];
      if (g) {
        class_spacing[classIndex(gt.nearest_width_mm[i])].push_back(spacing[i]);
        if (resolvable) {
          ++m.resolvable_gt_points;
          ++classOf(gt.nearest_width_mm[i]).resolvable_gt_points;
        }
      }
      if (resolvable && (g || p)) {
        if (p && g) ++m.resolvable.tp;
        else if (p) ++m.resolvable.fp;
        else ++m.resolvable.fn;
      }
    }
  }
  auto median = [](std::vector<float>& v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return static_cast<double>(v[v.size() / 2]);
  };
  for (std::size_t c = 0; c < m.by_width.size(); ++c) m.by_width[c].median_spacing_mm = 1e3 * median(class_spacing[c]);
  m.median_spacing_near_cracks_mm = 1e3 * median(near_spacing);
  m.resolvable.finalize();
  m.all.finalize();
  m.observed_only.finalize();
  for (auto& c : m.by_width) c.m.finalize();
  none.m.finalize();
  m.by_width.push_back(none);
  if (o.observed_only) {  // observed_fraction keeps its meaning: of all points
    m.observed = 0;
    for (std::size_t i = 0; i < n; ++i) m.observed += view_count.empty() || view_count[i] > 0;
  }
  m.observed_fraction = n > 0 ? static_cast<double>(m.observed) / static_cast<double>(n) : 0.0;
  return m;
}

std::vector<float> localPointSpacing(const std::vector<Eigen::Vector3f>& xyz, const std::vector<std::uint8_t>& where,
                                     int k) {
  if (where.size() != xyz.size()) throw std::invalid_argument("localPointSpacing: mask size differs from the cloud");
  if (k < 1) throw std::invalid_argument("localPointSpacing: k must be >= 1");
  std::vector<float> out(xyz.size(), std::numeric_limits<float>::quiet_NaN());
  if (xyz.size() <= static_cast<std::size_t>(k)) return out;
  const VoxelNeighbours nb(xyz, k);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, xyz.size(), 2048), [&](const tbb::blocked_range<std::size_t>& r) {
    std::vector<std::uint32_t> idx;
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      if (!where[i]) continue;
      nb.knn(i, k, &idx);
      if (idx.size() < static_cast<std::size_t>(k)) continue;
      const double rk = (xyz[idx.back()] - xyz[i]).norm();
      out[i] = static_cast<float>(std::sqrt(3.14159265358979323846 * rk * rk / k));
    }
  });
  return out;
}

void labelsFromCloud(const io::PointCloud& cloud, std::vector<std::uint8_t>* predicted,
                     std::vector<std::uint16_t>* view_count) {
  const std::size_t n = cloud.size();
  predicted->assign(n, 0);
  view_count->clear();
  if (cloud.has("crack_label")) {
    const auto& l = cloud.field("crack_label");
    for (std::size_t i = 0; i < n; ++i) (*predicted)[i] = l[i] >= 0.5 ? 1 : 0;
  } else if (cloud.has("crack_prob")) {
    const auto& l = cloud.field("crack_prob");
    for (std::size_t i = 0; i < n; ++i) (*predicted)[i] = l[i] >= 0.5 ? 1 : 0;
  } else {
    throw std::invalid_argument("cloud has neither crack_label nor crack_prob");
  }
  if (cloud.has("view_count")) {
    const auto& v = cloud.field("view_count");
    view_count->resize(n);
    for (std::size_t i = 0; i < n; ++i)
      (*view_count)[i] = static_cast<std::uint16_t>(std::clamp(v[i], 0.0, 65535.0));
  }
}

ColourError colourError(const std::vector<std::array<std::uint8_t, 3>>& fused,
                        const std::vector<Eigen::Vector3f>& reference, const std::vector<std::uint16_t>& view_count) {
  ColourError e;
  const std::size_t n = std::min(fused.size(), reference.size());
  std::array<double, 3> sxy{0, 0, 0}, sxx{0, 0, 0};
  double sum_abs = 0;
  std::vector<std::size_t> used;
  for (std::size_t i = 0; i < n; ++i) {
    if (!view_count.empty() && view_count[i] == 0) continue;
    if (!reference[i].allFinite()) continue;
    used.push_back(i);
    for (int c = 0; c < 3; ++c) {
      const double x = reference[i][c], y = fused[i][c];
      sum_abs += std::abs(x - y);
      sxy[c] += x * y;
      sxx[c] += x * x;
    }
  }
  e.points = used.size();
  if (used.empty()) return e;
  e.mae = sum_abs / (3.0 * used.size());
  for (int c = 0; c < 3; ++c) e.gain[c] = sxx[c] > 0 ? sxy[c] / sxx[c] : 1.0;
  double sum_g = 0;
  for (auto i : used)
    for (int c = 0; c < 3; ++c) sum_g += std::abs(e.gain[c] * reference[i][c] - fused[i][c]);
  e.mae_after_gain = sum_g / (3.0 * used.size());
  return e;
}

SemanticEvalPair evaluateSemanticAtTwoTolerances(const io::PointCloud& cloud, const std::vector<GtCrack>& cracks,
                                                 SemanticEvalOptions options, double strict_tolerance_m,
                                                 double tolerant_tolerance_m) {
  SemanticEvalPair r;
  std::vector<std::uint8_t> pred;
  std::vector<std::uint16_t> vc;
  labelsFromCloud(cloud, &pred, &vc);
  r.median_spacing_m = medianPointSpacing(cloud.xyz);
  r.strict_tolerance_m = strict_tolerance_m;
  r.tolerant_tolerance_m = tolerant_tolerance_m >= 0 ? tolerant_tolerance_m : r.median_spacing_m;
  std::vector<float> local_spacing;  // at points near a crack, from the first ground truth
  auto run = [&](double tolerance_m) {
    options.tolerance_m = tolerance_m;
    const PointGroundTruth gt = crackGroundTruth(cloud.xyz, cracks, options);
    if (local_spacing.empty()) {
      std::vector<std::uint8_t> near(cloud.size());
      for (std::size_t i = 0; i < cloud.size(); ++i) near[i] = std::isfinite(gt.nearest_width_mm[i]) ? 1 : 0;
      local_spacing = localPointSpacing(cloud.xyz, near);
    }
    return evaluateSemantic(pred, vc, gt, options, local_spacing);
  };
  r.strict = run(r.strict_tolerance_m);
  r.tolerant = run(r.tolerant_tolerance_m);
  return r;
}

nlohmann::json toJson(const BinaryMetrics& m) {
  return {{"tp", m.tp}, {"fp", m.fp}, {"fn", m.fn}, {"tn", m.tn},
          {"precision", m.precision}, {"recall", m.recall}, {"iou", m.iou}};
}

nlohmann::json toJson(const SemanticMetrics& m, double tolerance_m, double resolvable_factor) {
  nlohmann::json j{{"tolerance_mm", tolerance_m * 1e3}, {"points", m.points}, {"observed", m.observed},
                   {"observed_fraction", m.observed_fraction}, {"gt_crack_points", m.gt_crack_points},
                   {"predicted_crack_points", m.predicted_crack_points}, {"all", toJson(m.all)},
                   {"observed_only", toJson(m.observed_only)}};
  nlohmann::json w = nlohmann::json::array();
  for (const auto& c : m.by_width)
    w.push_back({{"class", c.name}, {"gt_points", c.gt_points}, {"median_spacing_mm", c.median_spacing_mm},
                 {"resolvable_gt_points", c.resolvable_gt_points}, {"metrics", toJson(c.m)}});
  j["by_width"] = std::move(w);
  j["resolvable"] = {{"rule", "local crack width >= factor x local point spacing"},
                     {"factor", resolvable_factor},
                     {"gt_points", m.resolvable_gt_points},
                     {"metrics", toJson(m.resolvable)}};
  j["median_spacing_near_cracks_mm"] = m.median_spacing_near_cracks_mm;
  return j;
}

nlohmann::json toJson(const ColourError& e) {
  return {{"points", e.points}, {"mae_255", e.mae}, {"mae_after_gain_255", e.mae_after_gain},
          {"gain_rgb", {e.gain[0], e.gain[1], e.gain[2]}},
          {"note", "reference = scene albedo in sRGB; rendered images add shading, hence the gain"}};
}

std::vector<std::array<std::uint8_t, 3>> rgbFromCloud(const io::PointCloud& cloud) {
  std::vector<std::array<std::uint8_t, 3>> rgb(cloud.size(), {0, 0, 0});
  if (!cloud.has("red")) return rgb;
  const auto &r = cloud.field("red"), &g = cloud.field("green"), &b = cloud.field("blue");
  for (std::size_t i = 0; i < cloud.size(); ++i)
    rgb[i] = {static_cast<std::uint8_t>(r[i]), static_cast<std::uint8_t>(g[i]), static_cast<std::uint8_t>(b[i])};
  return rgb;
}

}  // namespace crackscan::fusion
