#include "pipeline/report_viewer.h"

#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

#include "pipeline/report.h"

namespace crackscan::pipeline {

// Generated at build time (cmake/EmbedText.cmake): three.js with OrbitControls and the fat-line
// classes (empty when the build has no viewer), and report_viewer.js.
extern const char kViewerLibraryJs[];
extern const char kViewerAppJs[];

namespace {

/// Open-addressing set of 64-bit voxel keys (linear probing); far faster than std::unordered_set
/// for the tens of millions of look-ups of the level-of-detail order.
class KeySet {
 public:
  explicit KeySet(std::size_t expected) {
    std::size_t cap = 16;
    while (cap < 2 * expected + 16) cap <<= 1;
    slots_.assign(cap, 0);
    mask_ = cap - 1;
  }
  /// True when the key was not in the set.
  bool insert(std::uint64_t key) {
    const std::uint64_t k = key + 1;  // 0 marks an empty slot
    std::size_t i = mix(k) & mask_;
    while (slots_[i] != 0) {
      if (slots_[i] == k) return false;
      i = (i + 1) & mask_;
    }
    slots_[i] = k;
    return true;
  }

 private:
  static std::size_t mix(std::uint64_t x) {  // splitmix64 finaliser
    x ^= x >> 30;
    x *= 0xbf58476d1ce4e5b9ULL;
    x ^= x >> 27;
    x *= 0x94d049bb133111ebULL;
    return static_cast<std::size_t>(x ^ (x >> 31));
  }
  std::vector<std::uint64_t> slots_;
  std::size_t mask_ = 0;
};

/// 21 bits per axis (the levels stop at box side / 2^20).
std::uint64_t voxelKey(const Eigen::Vector3f& p, const Eigen::Vector3f& lo, double inv_h) {
  const auto c = [&](int k) {
    return static_cast<std::uint64_t>(std::max(0.0, std::floor((p[k] - lo[k]) * inv_h))) & 0x1fffffULL;
  };
  return c(0) | (c(1) << 21) | (c(2) << 42);
}

bool finite(const Eigen::Vector3f& p) { return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()); }

double round5(double v) { return std::round(v * 1e5) / 1e5; }

nlohmann::json vec(const Eigen::Vector3d& v) { return {round5(v.x()), round5(v.y()), round5(v.z())}; }

/// JSON text safe inside <script>: '<' only occurs in strings, where \u003c means the same.
std::string scriptJson(const nlohmann::json& j) {
  const std::string s = j.dump();
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    if (c == '<')
      o += "\\u003c";
    else
      o += c;
  }
  return o;
}

const char* kViewerStyle = R"(
#viewer-box{position:relative;height:var(--vh,620px);background:#1e2228;border:1px solid #ccc;overflow:hidden;touch-action:none}
#viewer-box canvas{display:block;width:100%;height:100%}
.viewer-bar{display:flex;flex-wrap:wrap;gap:6px 16px;align-items:center;font-size:.85em;margin:6px 0}
.viewer-bar label{white-space:nowrap}.viewer-bar button{font-size:1em}.viewer-bar input[type=range]{width:140px;vertical-align:middle}
.viewer-bar button.on{background:#245;color:#fff}
.viewer-legend{display:flex;flex-wrap:wrap;gap:4px 12px;font-size:.8em;align-items:center}
.viewer-legend i{display:inline-block;width:22px;height:5px;vertical-align:middle;margin-right:4px;border-radius:2px}
.viewer-legend .ramp{width:120px;height:9px;background:linear-gradient(90deg,#282c3c,#5a328c,#c83c50,#f5962a,#fafa96)}
#viewer-panel{position:absolute;top:8px;right:8px;width:330px;max-height:calc(100% - 16px);overflow:auto;background:#fff;
 border:1px solid #999;padding:8px 10px;font-size:.82em;box-shadow:0 2px 8px rgba(0,0,0,.4)}
#viewer-panel h4{margin:0 0 4px;font-size:1.15em}#viewer-panel svg{width:100%;height:auto}
#viewer-panel table{margin:4px 0}#viewer-panel figure{margin:4px 0;max-width:100%}#viewer-panel img{max-width:100%}
#viewer-panel .close{position:absolute;top:4px;right:6px;border:0;background:none;font-size:1.3em;cursor:pointer}
#viewer-msg{position:absolute;left:12px;top:10px;color:#f0f0f0;font-size:.9em;pointer-events:none;max-width:60%}
#viewer-label{position:absolute;padding:1px 5px;background:rgba(255,255,255,.92);border:1px solid #333;font-size:.85em;
 pointer-events:none;white-space:nowrap;display:none}
#viewer-status{font-size:.8em}
#viewer-scale{position:absolute;left:12px;bottom:10px;color:#f0f0f0;font-size:.8em;pointer-events:none}
#viewer-scale i{display:block;height:4px;border:1px solid #f0f0f0;border-top:0;margin-bottom:2px}
body.viewer-solo main{max-width:none;padding:0 8px}body.viewer-solo main>*:not(#viewer){display:none}
body.viewer-solo #viewer>h2,body.viewer-solo #viewer>.viewer-about{display:none}
)";

}  // namespace

void ViewerOptions::check() const {
  auto require = [](bool ok, const char* field, const char* why) {
    if (!ok) throw std::invalid_argument(std::string("viewer.") + field + ": " + why);
  };
  require(max_points >= 1 && max_points <= 20000000, "max_points", "must be in [1, 2e7] [points]");
  require(initial_points >= 1, "initial_points", "must be >= 1 [points]");
  require(first_voxel_m >= 0 && std::isfinite(first_voxel_m), "first_voxel_m", "must be >= 0 [m] (0: automatic)");
  require(height_px >= 100 && height_px <= 4000, "height_px", "must be in [100, 4000] [px]");
}

LodOrder lodOrder(const std::vector<Eigen::Vector3f>& xyz, const ViewerOptions& o) {
  o.check();
  LodOrder out;
  std::vector<std::uint32_t> remaining;
  remaining.reserve(xyz.size());
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity()), hi = -lo;
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    if (!finite(xyz[i])) continue;
    remaining.push_back(static_cast<std::uint32_t>(i));
    lo = lo.cwiseMin(xyz[i]);
    hi = hi.cwiseMax(xyz[i]);
  }
  if (remaining.empty()) return out;
  const std::size_t budget = std::min(o.max_points, remaining.size());
  std::mt19937 rng(o.seed);
  std::shuffle(remaining.begin(), remaining.end(), rng);
  const double side = std::max(1e-6, static_cast<double>((hi - lo).maxCoeff()));
  double h = o.first_voxel_m > 0 ? o.first_voxel_m : side / 8;
  out.index.reserve(budget);
  while (out.index.size() < budget && !remaining.empty()) {
    // Below side / 2^20 the keys would overflow 21 bits; the points left are kept in random order.
    const bool last = h < side / (1 << 20);
    const double inv_h = 1.0 / h;
    KeySet occupied(last ? 0 : out.index.size() + remaining.size());
    if (!last)
      for (const std::uint32_t i : out.index) occupied.insert(voxelKey(xyz[i], lo, inv_h));
    std::vector<std::uint32_t> next;
    next.reserve(remaining.size());
    for (const std::uint32_t i : remaining) {
      if (out.index.size() < budget && (last || occupied.insert(voxelKey(xyz[i], lo, inv_h))))
        out.index.push_back(i);
      else
        next.push_back(i);
    }
    if (out.levels.empty() || out.index.size() > out.levels.back().first) out.levels.emplace_back(out.index.size(), h);
    if (out.index.size() >= budget) break;
    remaining.swap(next);
    h /= 2;
  }
  return out;
}

ViewerPayload encodeViewerCloud(const ViewerCloud& c, const ViewerOptions& o) {
  const std::size_t n_in = c.xyz.size();
  auto check_size = [n_in](std::size_t n, const char* field) {
    if (n != 0 && n != n_in)
      throw std::invalid_argument(std::string("viewer cloud: ") + field + " has " + std::to_string(n) +
                                  " values for " + std::to_string(n_in) + " points");
  };
  check_size(c.rgb.size(), "rgb");
  check_size(c.crack_prob.size(), "crack_prob");
  check_size(c.crack_label.size(), "crack_label");
  ViewerPayload p;
  p.lod = lodOrder(c.xyz, o);
  const std::size_t n = p.points = p.lod.index.size();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const std::uint32_t i : p.lod.index) {
    lo = lo.cwiseMin(c.xyz[i].cast<double>());
    hi = hi.cwiseMax(c.xyz[i].cast<double>());
  }
  if (n == 0) lo = hi = Eigen::Vector3d::Zero();
  p.centre = (lo + hi) / 2;
  // Steps of the int16 grid over the box; error at most step / 2 (0.15 mm / 2 over 10 m).
  for (int k = 0; k < 3; ++k) p.step[k] = std::max((hi[k] - lo[k]) / 2, 1e-6) / 32767.0;
  p.bytes.assign(10 * n + (n + 7) / 8, 0);
  std::uint8_t* pos = p.bytes.data();
  std::uint8_t* rgb = pos + 6 * n;
  std::uint8_t* prob = rgb + 3 * n;
  std::uint8_t* bits = prob + n;
  for (std::size_t j = 0; j < n; ++j) {
    const std::uint32_t i = p.lod.index[j];
    for (int k = 0; k < 3; ++k) {
      const double q = std::clamp(std::round((c.xyz[i][k] - p.centre[k]) / p.step[k]), -32767.0, 32767.0);
      const auto u = static_cast<std::uint16_t>(static_cast<std::int16_t>(q));
      pos[6 * j + 2 * k] = static_cast<std::uint8_t>(u & 0xff);
      pos[6 * j + 2 * k + 1] = static_cast<std::uint8_t>(u >> 8);
      p.sum[k] += q * p.step[k];
    }
    for (int k = 0; k < 3; ++k) rgb[3 * j + k] = c.rgb.empty() ? 170 : c.rgb[i][k];
    const float pr = c.crack_prob.empty() ? 0.0f : c.crack_prob[i];
    prob[j] = static_cast<std::uint8_t>(std::lround(std::clamp(std::isfinite(pr) ? pr : 0.0f, 0.0f, 1.0f) * 255));
    if (!c.crack_label.empty() && c.crack_label[i]) {
      bits[j / 8] |= static_cast<std::uint8_t>(1u << (j % 8));
      ++p.crack_points;
    }
  }
  return p;
}

ViewerCloud decodeViewerCloud(const ViewerPayload& p) {
  const std::size_t n = p.points;
  if (p.bytes.size() != 10 * n + (n + 7) / 8)
    throw std::invalid_argument("viewer payload: " + std::to_string(p.bytes.size()) + " bytes for " +
                                std::to_string(n) + " points");
  ViewerCloud c;
  const std::uint8_t* pos = p.bytes.data();
  const std::uint8_t* rgb = pos + 6 * n;
  const std::uint8_t* prob = rgb + 3 * n;
  const std::uint8_t* bits = prob + n;
  for (std::size_t j = 0; j < n; ++j) {
    Eigen::Vector3f x;
    for (int k = 0; k < 3; ++k) {
      const auto q = static_cast<std::int16_t>(pos[6 * j + 2 * k] | (pos[6 * j + 2 * k + 1] << 8));
      x[k] = static_cast<float>(p.centre[k] + q * p.step[k]);
    }
    c.xyz.push_back(x);
    c.rgb.push_back({rgb[3 * j], rgb[3 * j + 1], rgb[3 * j + 2]});
    c.crack_prob.push_back(prob[j] / 255.0f);
    c.crack_label.push_back((bits[j / 8] >> (j % 8)) & 1);
  }
  return c;
}

const std::vector<double>& widthClassEdgesMm() {
  static const std::vector<double> edges{0.1, 0.2, 0.3, 0.5, 1.0};
  return edges;
}

int widthClass(double w) {
  if (!std::isfinite(w)) return -1;
  const auto& e = widthClassEdgesMm();
  // Class k holds [edge k-1, edge k): the count of edges <= w.
  return static_cast<int>(std::upper_bound(e.begin(), e.end(), w) - e.begin());
}

std::string widthClassColour(int cls) {
  // Cold to hot, readable on the dark view and on white.
  static const char* colours[] = {"#2c7bb6", "#00a6ca", "#7fc241", "#f2c500", "#f07c19", "#d7191c"};
  return cls >= 0 && cls < 6 ? colours[cls] : "#9a9a9a";
}

std::string widthClassLabel(int cls) {
  const auto& e = widthClassEdgesMm();
  auto num = [](double v) {
    char b[16];
    std::snprintf(b, sizeof(b), "%g", v);
    return std::string(b);
  };
  if (cls < 0 || cls > static_cast<int>(e.size())) return "not measured";
  if (cls == 0) return "< " + num(e[0]) + " mm";
  if (cls == static_cast<int>(e.size())) return "> " + num(e.back()) + " mm";
  return num(e[cls - 1]) + "-" + num(e[cls]) + " mm";
}

Eigen::Vector3f overviewDirection(const std::vector<Eigen::Vector3f>& xyz, const Eigen::Vector3f& up_in,
                                  const std::vector<Eigen::Vector3f>& viewpoints) {
  const Eigen::Vector3f up = up_in.norm() > 1e-6 ? up_in.normalized() : Eigen::Vector3f::UnitZ();
  // Horizontal basis (e1, e2) and the 2 x 2 covariance of the points in it.
  Eigen::Vector3f e1 = up.unitOrthogonal(), e2 = up.cross(e1);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::size_t m = 0;
  const std::size_t stride = std::max<std::size_t>(1, xyz.size() / 50000);
  for (std::size_t i = 0; i < xyz.size(); i += stride)
    if (finite(xyz[i])) {
      mean += xyz[i].cast<double>();
      ++m;
    }
  Eigen::Vector3f along = e1;
  if (m > 1) {
    mean /= static_cast<double>(m);
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (std::size_t i = 0; i < xyz.size(); i += stride) {
      if (!finite(xyz[i])) continue;
      const Eigen::Vector3d d = xyz[i].cast<double>() - mean;
      const Eigen::Vector2d h(d.dot(e1.cast<double>()), d.dot(e2.cast<double>()));
      cov += h * h.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const Eigen::Vector2d a = es.eigenvectors().col(1);  // largest eigenvalue last
    along = (a.x() * e1.cast<double>() + a.y() * e2.cast<double>()).cast<float>().normalized();
  }
  Eigen::Vector3f side = up.cross(along).normalized();
  float elevation = 1;
  if (!viewpoints.empty() && m > 0) {
    // Look from where the cameras were: their side, above or below.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& v : viewpoints) c += v.cast<double>();
    const Eigen::Vector3f d = (c / static_cast<double>(viewpoints.size()) - mean).cast<float>();
    if (d.dot(side) < 0) side = -side;
    if (d.dot(along) < 0) along = -along;
    if (d.dot(up) < -0.05f * d.norm()) elevation = -1;
  }
  const float el = 30.0f * static_cast<float>(M_PI) / 180, az = 25.0f * static_cast<float>(M_PI) / 180;
  return (std::cos(el) * (std::cos(az) * side + std::sin(az) * along) + elevation * std::sin(el) * up).normalized();
}

ViewerHtml renderViewerHtml(const ViewerData& d) {
  d.options.check();
  ViewerHtml out;
  std::ostringstream s;
  s << "<section id=\"viewer\">\n<h2>3D view</h2>\n<style>" << kViewerStyle << "</style>\n";
  if (!viewerAvailable()) {
    s << "<p class=\"warn\">This build has no 3D view (three.js was not found at build time: install Debian "
         "libjs-three and configure again).</p>\n</section>\n";
    out.section = s.str();
    return out;
  }
  const ViewerPayload p = encodeViewerCloud(d.cloud, d.options);
  const std::size_t source = d.source_points ? d.source_points : d.cloud.xyz.size();

  s << "<p class=\"muted viewer-about\">Drag: orbit, right-drag or shift-drag: pan, wheel: zoom. Click a crack for its "
       "figures; <b>measure</b>, then click two points for their distance. The cloud is "
    << htmlEscape(d.source.empty() ? std::string("the semantic cloud") : d.source)
    << " in level-of-detail order: coarse first, finer when zoomed in (or by the slider). Positions in "
    << htmlEscape(d.frame)
    << " [m]; lengths, widths and measured distances in mm.</p>\n";
  s << "<div class=\"viewer-bar\">"
       "<span>colour: <label><input type=\"radio\" name=\"vcolor\" value=\"rgb\" checked> true colour</label> "
       "<label><input type=\"radio\" name=\"vcolor\" value=\"prob\"> crack probability</label> "
       "<label><input type=\"radio\" name=\"vcolor\" value=\"label\"> crack label</label> "
       "<label><input type=\"radio\" name=\"vcolor\" value=\"grey\"> grey</label></span>"
       "<label><input type=\"checkbox\" id=\"vcracks\" checked> cracks</label>"
       "<label>crack colour <select id=\"vcrackcolor\"><option value=\"local\">width along the crack</option>"
       "<option value=\"max\">max width of the crack</option></select></label>"
       "<label><input type=\"checkbox\" id=\"vpath\" checked> camera path</label>"
       "</div>\n<div class=\"viewer-bar\">"
       "<label>points <input type=\"range\" id=\"vpoints\" min=\"0\" max=\"1000\" value=\"0\"></label>"
       "<label><input type=\"checkbox\" id=\"vauto\" checked> more when zoomed</label>"
       "<label>point size <input type=\"range\" id=\"vsize\" min=\"0.5\" max=\"4\" step=\"0.1\" value=\"1.5\"></label>"
       "<button type=\"button\" id=\"vmeasure\">measure</button>"
       "<span>view: <button type=\"button\" data-view=\"overview\">member</button>"
       "<button type=\"button\" data-view=\"top\">top</button><button type=\"button\" data-view=\"bottom\">bottom</button>"
       "<button type=\"button\" data-view=\"front\">front</button><button type=\"button\" data-view=\"side\">side</button></span>"
       "</div>\n";
  s << "<div id=\"viewer-box\" style=\"--vh:" << d.options.height_px
    << "px\"><div id=\"viewer-msg\">3D view loading&hellip;</div><div id=\"viewer-label\"></div>"
       "<div id=\"viewer-panel\" hidden></div>"
       "<div id=\"viewer-scale\"><i></i><span></span></div></div>\n";
  s << "<div class=\"viewer-legend\"><span>crack width:</span>";
  for (int k = 0; k <= static_cast<int>(widthClassEdgesMm().size()); ++k)
    s << "<span><i style=\"background:" << widthClassColour(k) << "\"></i>" << htmlEscape(widthClassLabel(k)) << "</span>";
  s << "<span><i style=\"background:" << widthClassColour(-1) << "\"></i>not measured</span>"
    << "<span id=\"vlegend-prob\" hidden><i class=\"ramp\"></i>crack probability 0 &rarr; 1</span>"
    << "<span id=\"vlegend-label\" hidden><i style=\"background:#ff2828\"></i>crack point</span>"
    << "<span><i style=\"background:#4fc3f7\"></i>camera path, <i style=\"background:#ffffff;width:6px;height:6px;border:1px solid #555\"></i>keyframes</span>"
    << "</div>\n<p id=\"viewer-info\" class=\"muted\"></p>\n<p id=\"viewer-measure\" class=\"muted\" hidden></p>\n"
    << "<p id=\"viewer-status\" data-status=\"loading\" class=\"muted\">viewer loading</p>\n</section>\n";
  out.section = s.str();

  // ---- data and scripts
  nlohmann::json meta;
  meta["points"] = p.points;
  meta["source_points"] = source;
  meta["crack_points"] = p.crack_points;
  meta["centre"] = {p.centre.x(), p.centre.y(), p.centre.z()};
  meta["step"] = {p.step.x(), p.step.y(), p.step.z()};
  meta["sum"] = {p.sum.x(), p.sum.y(), p.sum.z()};
  meta["initial_points"] = std::min(d.options.initial_points, p.points);
  meta["max_points"] = d.options.max_points;
  nlohmann::json levels = nlohmann::json::array();
  for (const auto& [end, h] : p.lod.levels) levels.push_back({{"end", end}, {"voxel", h}});
  meta["levels"] = levels;
  const Eigen::Vector3f up = d.up.norm() > 1e-6 ? d.up.normalized() : Eigen::Vector3f::UnitZ();
  meta["up"] = {up.x(), up.y(), up.z()};
  meta["frame"] = d.frame;
  std::vector<Eigen::Vector3f> kf_centres;
  for (const auto& k : d.keyframes) kf_centres.push_back(k.p_world);
  const Eigen::Vector3f dir = overviewDirection(d.cloud.xyz, up, kf_centres);
  meta["overview"] = {dir.x(), dir.y(), dir.z()};
  const Eigen::Vector3f along = up.cross(dir).normalized();  // a horizontal axis for the top view
  meta["along"] = {along.x(), along.y(), along.z()};
  meta["classes"] = nlohmann::json::array();
  for (int k = -1; k <= static_cast<int>(widthClassEdgesMm().size()); ++k)
    meta["classes"].push_back({{"cls", k}, {"colour", widthClassColour(k)}, {"label", widthClassLabel(k)}});
  meta["edges"] = widthClassEdgesMm();
  auto local = [&](const Eigen::Vector3f& v) { return vec(v.cast<double>() - p.centre); };
  nlohmann::json cracks = nlohmann::json::array();
  for (const auto& c : d.cracks) {
    nlohmann::json jc{{"id", c.id},
                      {"length_mm", c.length_mm},
                      {"max_width_mm", c.max_width_mm},
                      {"mean_width_mm", c.mean_width_mm},
                      {"stations_measured", c.stations_measured},
                      {"stations", c.stations}};
    nlohmann::json pts = nlohmann::json::array(), w = nlohmann::json::array(), nrm = nlohmann::json::array();
    for (std::size_t i = 0; i < c.polyline.size(); ++i) {
      if (!finite(c.polyline[i])) continue;
      pts.push_back(local(c.polyline[i]));
      const float wi = i < c.width_mm.size() ? c.width_mm[i] : static_cast<float>(c.max_width_mm);
      w.push_back(std::isfinite(wi) ? nlohmann::json(std::round(wi * 1e4) / 1e4) : nlohmann::json(nullptr));
      if (i < c.normal.size() && finite(c.normal[i]) && c.normal[i].norm() > 1e-6) {
        const Eigen::Vector3f n = c.normal[i].normalized();
        nrm.push_back({std::round(n.x() * 1e3) / 1e3, std::round(n.y() * 1e3) / 1e3, std::round(n.z() * 1e3) / 1e3});
      } else {
        nrm.push_back({0, 0, 0});
      }
    }
    if (pts.size() < 2) continue;
    jc["points"] = pts;
    jc["width"] = w;
    jc["normal"] = nrm;
    cracks.push_back(jc);
  }
  meta["cracks"] = cracks;
  // The path at most every 2 mm (at most 4000 points), the keyframes as centre and axis.
  nlohmann::json path = nlohmann::json::array();
  const std::size_t pstride = std::max<std::size_t>(1, d.path.size() / 4000);
  for (std::size_t i = 0; i < d.path.size(); i += pstride)
    if (finite(d.path[i])) path.push_back(local(d.path[i]));
  meta["path"] = path;
  nlohmann::json kfs = nlohmann::json::array();
  for (const auto& k : d.keyframes)
    if (finite(k.p_world) && finite(k.axis))
      kfs.push_back({{"p", local(k.p_world)}, {"axis", vec(k.axis.cast<double>().normalized())}});
  meta["keyframes"] = kfs;

  std::ostringstream js;
  // Errors anywhere on the page (three.js reports shader and context failures by console.error)
  // go to the status line, which the browser check reads (scripts/check-report.sh).
  js << "<script>\nwindow.__viewerErrors=[];(function(){function note(m){window.__viewerErrors.push(m);"
        "window.__viewerStatus='viewer-error: '+m;var s=document.getElementById('viewer-status');"
        "if(s){s.setAttribute('data-status','error');s.textContent='viewer-error: '+m;}}"
        "window.addEventListener('error',function(e){note((e&&e.message)||'script error');});"
        "var ce=console.error;console.error=function(){note(Array.prototype.map.call(arguments,String).join(' '));"
        "return ce.apply(console,arguments);};window.__viewerNote=note;})();\n</script>\n";
  js << "<!-- " << viewerLibraryVersion()
     << " (c) 2010-2017 three.js authors, MIT (Expat) licence; from Debian libjs-three -->\n<script>\n"
     << kViewerLibraryJs << "\n</script>\n";
  js << "<script type=\"application/json\" id=\"viewer-meta\">" << scriptJson(meta) << "</script>\n";
  js << "<script type=\"application/octet-stream\" id=\"viewer-cloud\">" << base64Encode(p.bytes) << "</script>\n";
  js << "<script>\n" << kViewerAppJs << "\n</script>\n";
  out.scripts = js.str();
  return out;
}

bool viewerAvailable() { return kViewerLibraryJs[0] != '\0'; }

std::string viewerLibraryVersion() {
#ifdef CRACKSCAN_THREE_REVISION
  return viewerAvailable() ? std::string("three.js r") + CRACKSCAN_THREE_REVISION : std::string();
#else
  return viewerAvailable() ? "three.js" : "";
#endif
}

}  // namespace crackscan::pipeline
