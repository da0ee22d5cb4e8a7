// compare.html: one self-contained page. The change map projects both crack sets (A's frame) onto
// the plane of A's cracks (their two principal axes); A's crack maps, where the run wrote them,
// are inlined as images. Plots are inline SVG, no script.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "monitor/compare.h"

namespace crackscan::monitor {
namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else if (c == '"') o += "&quot;";
    else o += c;
  }
  return o;
}

std::string fmt(double v, int digits = 2) {
  if (!std::isfinite(v)) return "-";
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(in[i]) << 16) | (static_cast<unsigned char>(in[i + 1]) << 8) |
                       static_cast<unsigned char>(in[i + 2]);
    out += t[v >> 18], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += t[v & 63];
  }
  if (i < in.size()) {
    unsigned v = static_cast<unsigned char>(in[i]) << 16;
    if (i + 1 < in.size()) v |= static_cast<unsigned char>(in[i + 1]) << 8;
    out += t[v >> 18], out += t[(v >> 12) & 63];
    out += i + 1 < in.size() ? t[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

const char* statusColour(const std::string& s) {
  if (s == "grown") return "#d62728";
  if (s == "new") return "#c217b8";
  if (s == "new-unconfirmed") return "#e7a6e2";
  if (s == "vanished-unconfirmed") return "#9ecae1";
  if (s == "vanished") return "#1f77b4";
  if (s == "narrowed" || s == "shortened") return "#17becf";
  return "#2ca02c";
}

/// Map of both crack sets projected onto the plane of A's cracks.
std::string changeMap(const CompareResult& r) {
  std::vector<Vec3> all;
  for (const auto& c : r.cracks_a) all.insert(all.end(), c.polyline.begin(), c.polyline.end());
  for (const auto& c : r.cracks_b) all.insert(all.end(), c.polyline.begin(), c.polyline.end());
  if (all.size() < 2) return "<p>No cracks in either run.</p>";
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : all) c += p;
  c /= static_cast<double>(all.size());
  Mat3 C = Mat3::Zero();
  for (const Vec3& p : all) C += (p - c) * (p - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
  const Vec3 u = es.eigenvectors().col(2), v = es.eigenvectors().col(1);
  double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
  for (const Vec3& p : all) {
    const double a = (p - c).dot(u), b = (p - c).dot(v);
    u0 = std::min(u0, a), u1 = std::max(u1, a), v0 = std::min(v0, b), v1 = std::max(v1, b);
  }
  const double W = 1100, pad = 40;
  const double span = std::max({u1 - u0, 1e-3});
  const double k = (W - 2 * pad) / span;
  const double H = std::clamp((v1 - v0) * k + 2 * pad, 200.0, 900.0);
  const double kk = std::min(k, (H - 2 * pad) / std::max(v1 - v0, 1e-3));
  auto X = [&](const Vec3& p) { return pad + ((p - c).dot(u) - u0) * kk; };
  auto Y = [&](const Vec3& p) { return H - pad - ((p - c).dot(v) - v0) * kk; };
  auto path = [&](const std::vector<Vec3>& pts) {
    std::ostringstream s;
    if (pts.empty()) return std::string("M0,0");
    s.precision(5);
    for (std::size_t i = 0; i < pts.size(); i += std::max<std::size_t>(1, pts.size() / 400))
      s << (i ? " L" : "M") << X(pts[i]) << "," << Y(pts[i]);
    s << " L" << X(pts.back()) << "," << Y(pts.back());
    return s.str();
  };
  std::map<int, const GrowthCrack*> ga, gb;
  for (const auto& x : r.cracks_a) ga[x.id] = &x;
  for (const auto& x : r.cracks_b) gb[x.id] = &x;
  std::ostringstream o;
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "' viewBox='0 0 " << W << " "
    << H << "'>";
  // Scale bar: 100 mm.
  o << "<line x1='" << pad << "' y1='" << H - 12 << "' x2='" << pad + 0.1 * kk << "' y2='" << H - 12
    << "' stroke='#000' stroke-width='2'/><text x='" << pad + 0.1 * kk + 6 << "' y='" << H - 8
    << "' font-size='11'>100 mm</text>";
  for (const CrackChange& ch : r.changes) {
    const char* col = statusColour(ch.status);
    for (int id : ch.match.a)
      o << "<path d='" << path(ga[id]->polyline) << "' fill='none' stroke='" << (ch.match.b.empty() ? col : "#999")
        << "' stroke-width='" << (ch.match.b.empty() ? 3 : 5) << "' stroke-opacity='0.55'"
        << (ch.match.b.empty() ? " stroke-dasharray='6,4'" : "") << "/>";
    for (int id : ch.match.b)
      o << "<path d='" << path(gb[id]->polyline) << "' fill='none' stroke='" << col << "' stroke-width='1.6'"
        << (ch.status == "new-unconfirmed" ? " stroke-dasharray='3,3'" : "") << "/>";
    for (const auto& e : ch.growth.ends)
      if (e.significant)
        o << "<circle cx='" << X(e.end_b) << "' cy='" << Y(e.end_b) << "' r='5' fill='none' stroke='" << col
          << "' stroke-width='1.5'/>";
    o << "<text x='" << X(ch.centre) + 6 << "' y='" << Y(ch.centre) - 6 << "' font-size='12' fill='" << col << "'>"
      << ch.group << "</text>";
  }
  o << "</svg>";
  o << "<p class='legend'>grey (wide): A's cracks; thin lines: B's cracks in A's frame, by status: "
       "<span style='color:#d62728'>grown</span>, <span style='color:#2ca02c'>unchanged</span>, "
       "<span style='color:#c217b8'>new</span>, <span style='color:#e7a6e2'>new (unconfirmed)</span>, "
       "<span style='color:#17becf'>narrowed / shortened</span>; dashed: "
       "<span style='color:#1f77b4'>vanished</span> (A only); circles: significant end changes. Labels: group.</p>";
  return o.str();
}

/// Width along A's crack: A's stations and B's widths at the same places, with 2-sigma bars.
std::string widthPlot(const CrackChange& ch) {
  const auto& st = ch.growth.stations;
  if (st.empty()) return "";
  double s0 = 1e9, s1 = -1e9, w1 = 0;
  for (const auto& s : st) {
    s0 = std::min(s0, s.s_mm), s1 = std::max(s1, s.s_mm);
    w1 = std::max(w1, s.width_a_mm + 2 * s.sigma_a_mm);
    if (s.b_crack >= 0) w1 = std::max(w1, s.width_b_mm + 2 * s.sigma_b_mm);
  }
  if (s1 <= s0) s1 = s0 + 10;
  w1 = std::max(0.1, 1.1 * w1);
  const double W = 520, H = 190, l = 44, rpad = 10, t = 10, b = 28;
  auto X = [&](double s) { return l + (s - s0) / (s1 - s0) * (W - l - rpad); };
  auto Y = [&](double w) { return H - b - w / w1 * (H - t - b); };
  std::ostringstream o;
  o.precision(5);
  o << "<svg xmlns='http://www.w3.org/2000/svg' width='" << W << "' height='" << H << "'>";
  for (int i = 0; i <= 4; ++i) {
    const double w = w1 * i / 4;
    o << "<line x1='" << l << "' x2='" << W - rpad << "' y1='" << Y(w) << "' y2='" << Y(w)
      << "' stroke='#eee'/><text x='2' y='" << Y(w) + 4 << "' font-size='10'>" << fmt(w, 2) << "</text>";
  }
  o << "<text x='" << l << "' y='" << H - 6 << "' font-size='10'>s along A [mm]: " << fmt(s0, 0) << " - "
    << fmt(s1, 0) << "; width [mm]</text>";
  for (const int side : {0, 1}) {
    const char* col = side == 0 ? "#1f77b4" : "#ff7f0e";
    std::ostringstream line;
    int crack = -1;
    bool open = false;
    for (const auto& s : st) {
      if (side == 1 && s.b_crack < 0) {
        open = false;
        continue;
      }
      if (s.a_crack != crack) open = false, crack = s.a_crack;
      const double w = side == 0 ? s.width_a_mm : s.width_b_mm, sg = side == 0 ? s.sigma_a_mm : s.sigma_b_mm;
      line << (open ? " L" : " M") << X(s.s_mm) << "," << Y(w);
      open = true;
      const double x = X(s.s_mm) + (side ? 1.5 : -1.5);
      o << "<line x1='" << x << "' x2='" << x << "' y1='" << Y(std::max(0.0, w - 2 * sg)) << "' y2='" << Y(w + 2 * sg)
        << "' stroke='" << col << "' stroke-opacity='0.35'/>";
      if (side == 1 && s.significant)
        o << "<circle cx='" << X(s.s_mm) << "' cy='" << Y(w) << "' r='3.5' fill='none' stroke='#d62728'/>";
    }
    o << "<path d='" << line.str() << "' fill='none' stroke='" << col << "' stroke-width='1.5'/>";
  }
  o << "<text x='" << W - 150 << "' y='20' font-size='11' fill='#1f77b4'>A (before)</text><text x='" << W - 80
    << "' y='20' font-size='11' fill='#ff7f0e'>B (after)</text></svg>";
  return o.str();
}

std::string ids(const std::vector<int>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s.empty() ? "-" : s;
}

int statusRank(const std::string& s) {
  if (s == "grown") return 0;
  if (s == "new") return 1;
  if (s == "vanished") return 2;
  if (s == "narrowed" || s == "shortened") return 3;
  if (s == "new-unconfirmed" || s == "vanished-unconfirmed") return 5;
  return 4;
}

}  // namespace

std::string compareHtml(const CompareResult& r, const RunData& a, const RunData& b) {
  const RegistrationResult& g = r.registration;
  std::ostringstream h;
  h << "<!DOCTYPE html><html><head><meta charset='utf-8'><title>crackscan compare</title><style>"
       "body{font-family:sans-serif;margin:20px;color:#222;background:#fafafa}table{border-collapse:collapse;font-size:13px}"
       "td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}th{background:#eee}td.l{text-align:left}"
       "svg{background:#fff;border:1px solid #ddd}.legend{font-size:12px;color:#555}.plots{display:flex;flex-wrap:wrap;gap:12px}"
       ".plot{font-size:12px}.bad{color:#b00}.good{color:#080}img.crackmap{max-width:100%;background:#fff;border:1px solid #ddd}"
       "</style></head><body>";
  h << "<h1>Crack changes</h1><p>Before (A): <code>" << esc(a.dir) << "</code> (" << a.inventory.cracks.size()
    << " cracks)<br>After (B): <code>" << esc(b.dir) << "</code> (" << b.inventory.cracks.size()
    << " cracks)<br>All positions in A's frame.</p>";
  h << "<h2>Registration</h2><p>Quality <b class='" << (g.quality == "good" ? "good" : "bad") << "'>" << g.quality
    << "</b>: residual RMS " << fmt(1e3 * g.rms_m, 2) << " mm (median " << fmt(1e3 * g.median_m, 2)
    << " mm), overlap " << fmt(100 * g.overlap, 1) << " %, condition " << fmt(g.condition, 3) << ", coarse start "
    << esc(g.coarse_method) << " (score " << fmt(g.coarse_score, 2) << "), " << g.region_points_a << " / "
    << g.region_points_b << " region points.";
  for (const auto& n : g.notes) h << "<br>&middot; " << esc(n);
  h << "</p>";
  h << "<h2>Summary</h2><p>" << r.grown << " grown, " << r.new_cracks << " new, " << r.vanished << " vanished, "
    << r.unchanged << " unchanged (" << r.changes.size() << " groups).</p>";
  h << "<h2>Change map</h2>" << changeMap(r);
  if (!a.crackmap_svgs.empty()) {
    h << "<h2>Crack maps of A</h2>";
    for (const auto& f : a.crackmap_svgs) {
      std::ifstream in(f, std::ios::binary);
      std::ostringstream s;
      s << in.rdbuf();
      h << "<p>" << esc(f) << "</p><img class='crackmap' alt='crack map' src='data:image/svg+xml;base64,"
        << base64(s.str()) << "'>";
    }
  }
  std::vector<const CrackChange*> order;
  for (const auto& c : r.changes) order.push_back(&c);
  std::stable_sort(order.begin(), order.end(), [](const CrackChange* x, const CrackChange* y) {
    return statusRank(x->status) < statusRank(y->status);
  });
  h << "<h2>Cracks by change</h2><table><tr><th>group</th><th>status</th><th>kind</th><th>A</th><th>B</th>"
       "<th>length A [mm]</th><th>length B [mm]</th><th>max width A [mm]</th><th>max width B [mm]</th>"
       "<th>median &Delta;w [mm]</th><th>&sigma; median [mm]</th><th>pairs (signif.)</th><th>end changes [mm]</th></tr>";
  for (const CrackChange* c : order) {
    h << "<tr><td>" << c->group << "</td><td class='l' style='color:" << statusColour(c->status) << "'>" << c->status
      << "</td><td class='l'>" << c->match.kind << "</td><td>" << ids(c->match.a) << "</td><td>" << ids(c->match.b)
      << "</td><td>" << fmt(c->length_a_mm, 0) << "</td><td>" << fmt(c->length_b_mm, 0) << "</td><td>"
      << fmt(c->max_width_a_mm, 2) << "</td><td>" << fmt(c->max_width_b_mm, 2) << "</td>";
    if (!c->match.a.empty() && !c->match.b.empty()) {
      h << "<td>" << (c->growth.width_significant ? "<b>" : "") << fmt(c->growth.median_change_mm, 3)
        << (c->growth.width_significant ? "</b>" : "") << "</td><td>" << fmt(c->growth.median_sigma_of_median_mm, 3)
        << "</td><td>" << c->growth.pairs << " (" << c->growth.significant_pairs << ")</td><td class='l'>";
      for (const auto& e : c->growth.ends)
        h << e.a_crack << (e.at_start ? " start " : " end ") << (e.significant ? "<b>" : "") << fmt(e.change_mm, 0)
          << (e.significant ? "</b>" : "") << "; ";
      h << "</td>";
    } else {
      h << "<td>-</td><td>-</td><td>-</td><td>-</td>";
    }
    h << "</tr>";
  }
  h << "</table><p class='legend'>Bold: significant (beyond 2 combined sigma). &Delta;w = B - A at A's stations; "
       "end change &gt; 0: B's crack reaches further.</p>";
  h << "<h2>Width along each matched crack</h2><div class='plots'>";
  for (const CrackChange* c : order) {
    if (c->match.a.empty() || c->match.b.empty() || c->growth.stations.empty()) continue;
    h << "<div class='plot'>group " << c->group << " (" << c->status << "): A " << ids(c->match.a) << ", B "
      << ids(c->match.b) << "<br>" << widthPlot(*c) << "</div>";
  }
  h << "</div></body></html>\n";
  return h.str();
}

}  // namespace crackscan::monitor
