#include "pipeline/report.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace crackscan::pipeline {
namespace {

std::string fmt(double v, int decimals) {
  if (!std::isfinite(v)) return "&ndash;";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

/// A "nice" tick step (1, 2, 5 x 10^k) for about `n` ticks over `range`.
double niceStep(double range, int n) {
  if (!(range > 0)) return 1;
  const double raw = range / n;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double r = raw / mag;
  return (r < 1.5 ? 1 : r < 3.5 ? 2 : r < 7.5 ? 5 : 10) * mag;
}

std::string tickLabel(double v, double step) {
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step) - 1e-9));
  return fmt(std::abs(v) < step * 1e-6 ? 0.0 : v, std::min(decimals, 6));
}

const char* kStyle = R"(
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;color:#222;background:#f6f6f4}
main{max-width:1100px;margin:0 auto;padding:16px 24px 48px}
h1{font-size:1.6em;margin:.4em 0 .1em}h2{font-size:1.25em;margin-top:1.8em;border-bottom:2px solid #ccc;padding-bottom:.2em}
h3{font-size:1.05em;margin:1.2em 0 .4em}
table{border-collapse:collapse;margin:.4em 0 1em;font-size:.9em;background:#fff}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eee}
td.l,th.l{text-align:left}
.figs td:first-child{text-align:left;color:#555}
.imgs{display:flex;flex-wrap:wrap;gap:12px}.imgs figure{margin:0;background:#fff;padding:6px;border:1px solid #ddd}
figcaption{font-size:.8em;color:#555;max-width:100%}
.crops figure{max-width:240px}
img{display:block;max-width:100%;image-rendering:auto}
pre{background:#fff;border:1px solid #ddd;padding:8px;font-size:.8em;max-height:420px;overflow:auto}
.warn{color:#a04000}.muted{color:#777}.bad{color:#b00}
details{margin:.4em 0}summary{cursor:pointer;color:#245}
svg{background:#fff;border:1px solid #ddd}
.crackmap{margin:0 0 16px;background:#fff;padding:6px;border:1px solid #ddd}
.crackmap-svg{overflow:auto;max-width:100%}.crackmap-svg svg{max-width:100%;height:auto;border:0}
)";

void figuresTable(std::ostringstream& h, const std::vector<Figure>& figs) {
  if (figs.empty()) return;
  h << "<table class=\"figs\">\n";
  for (const auto& [k, v] : figs) h << "<tr><td>" << htmlEscape(k) << "</td><td>" << htmlEscape(v) << "</td></tr>\n";
  h << "</table>\n";
}

void imageFigure(std::ostringstream& h, const ReportImage& im, int max_width = 0, const char* cls = nullptr) {
  if (im.image.empty()) return;
  h << "<figure" << (cls ? std::string(" class=\"") + cls + "\"" : std::string()) << ">";
  if (!im.title.empty()) h << "<figcaption><b>" << htmlEscape(im.title) << "</b></figcaption>";
  h << "<img alt=\"" << htmlEscape(im.title) << "\" src=\"" << pngDataUri(im.image) << "\"";
  if (max_width > 0) h << " style=\"width:" << std::min(max_width, im.image.cols * 2) << "px\"";
  h << ">";
  if (!im.caption.empty()) h << "<figcaption>" << htmlEscape(im.caption) << "</figcaption>";
  h << "</figure>\n";
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// Value of an attribute or url( ) starting at `i` (after the name): skips blanks, '=', '(' and a
/// quote; returns the next 8 characters.
std::string valueAt(const std::string& s, std::size_t i) {
  while (i < s.size() && (std::isspace(static_cast<unsigned char>(s[i])) || s[i] == '=' || s[i] == '(' ||
                          s[i] == '"' || s[i] == '\''))
    ++i;
  return s.substr(i, 8);
}

}  // namespace

std::string inlineSvg(const std::string& text, const std::string& what) {
  const std::size_t b = text.find("<svg");
  const std::size_t e = text.rfind("</svg>");
  if (b == std::string::npos || e == std::string::npos || e < b)
    throw std::invalid_argument(what + ": no <svg> element");
  std::string svg = text.substr(b, e + 6 - b);
  const std::string l = lower(svg);
  if (l.find("<script") != std::string::npos) throw std::invalid_argument(what + ": holds a <script>");
  if (l.find("<foreignobject") != std::string::npos) throw std::invalid_argument(what + ": holds a <foreignObject>");
  // Event handlers (onload=, onclick=, ...): " on" + letters + '=' inside a tag.
  for (std::size_t i = l.find(" on"); i != std::string::npos; i = l.find(" on", i + 1)) {
    std::size_t j = i + 3;
    while (j < l.size() && std::isalpha(static_cast<unsigned char>(l[j]))) ++j;
    while (j < l.size() && std::isspace(static_cast<unsigned char>(l[j]))) ++j;
    if (j > i + 3 && j < l.size() && l[j] == '=' && l.rfind('<', i) != std::string::npos &&
        (l.rfind('>', i) == std::string::npos || l.rfind('>', i) < l.rfind('<', i)))
      throw std::invalid_argument(what + ": holds an event handler attribute near '" + svg.substr(i + 1, 16) + "'");
  }
  // References: only fragments (#id) and data: URIs stay inside the page.
  for (const char* key : {"href", "url(", "@import"}) {
    const std::size_t n = std::strlen(key);
    for (std::size_t i = l.find(key); i != std::string::npos; i = l.find(key, i + n)) {
      const std::string v = valueAt(l, i + n);
      const bool attr = key[0] != 'h' || (i + n < l.size() && (l[i + n] == '=' || std::isspace(static_cast<unsigned char>(l[i + n]))));
      if (!attr) continue;  // "href" inside a word
      if (std::string(key) == "@import" || (v.rfind("#", 0) != 0 && v.rfind("data:", 0) != 0))
        throw std::invalid_argument(what + ": external reference '" + svg.substr(i, 40) + "'");
    }
  }
  return svg;
}

std::string htmlEscape(const std::string& s) {
  std::string o;
  o.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&#39;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string base64Encode(const std::vector<unsigned char>& b) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string o;
  o.reserve((b.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < b.size(); i += 3) {
    const unsigned v = (b[i] << 16) | (b[i + 1] << 8) | b[i + 2];
    o += t[v >> 18];
    o += t[(v >> 12) & 63];
    o += t[(v >> 6) & 63];
    o += t[v & 63];
  }
  if (i + 1 == b.size()) {
    const unsigned v = b[i] << 16;
    o += t[v >> 18];
    o += t[(v >> 12) & 63];
    o += "==";
  } else if (i + 2 == b.size()) {
    const unsigned v = (b[i] << 16) | (b[i + 1] << 8);
    o += t[v >> 18];
    o += t[(v >> 12) & 63];
    o += t[(v >> 6) & 63];
    o += '=';
  }
  return o;
}

std::string pngDataUri(const cv::Mat& image) {
  std::vector<unsigned char> buf;
  cv::Mat img = image;
  if (img.depth() != CV_8U) img.convertTo(img, CV_8U, img.depth() == CV_16U ? 1.0 / 257 : 255.0);
  if (!cv::imencode(".png", img, buf, {cv::IMWRITE_PNG_COMPRESSION, 6}))
    throw std::runtime_error("report: cannot encode an image as PNG");
  return "data:image/png;base64," + base64Encode(buf);
}

std::string svgPlot(const PlotSpec& spec) {
  const int W = spec.width, H = spec.height;
  const double ml = 56, mr = 12, mt = spec.title.empty() ? 10 : 26, mb = 40;
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& s : spec.series)
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      const double e = i < s.err.size() && std::isfinite(s.err[i]) ? s.err[i] : 0.0;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i] - e);
      y1 = std::max(y1, s.y[i] + e);
    }
  if (!std::isfinite(x0)) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (spec.y_from_zero) y0 = std::min(y0, 0.0);
  if (x1 - x0 < 1e-12) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 < 1e-12) y1 = y0 + 1;
  y1 += 0.05 * (y1 - y0);
  const double xs = niceStep(x1 - x0, 8), ys = niceStep(y1 - y0, 5);
  x0 = std::floor(x0 / xs) * xs;
  x1 = std::ceil(x1 / xs) * xs;
  y0 = std::floor(y0 / ys) * ys;
  y1 = std::ceil(y1 / ys) * ys;
  auto X = [&](double x) { return ml + (x - x0) / (x1 - x0) * (W - ml - mr); };
  auto Y = [&](double y) { return H - mb - (y - y0) / (y1 - y0) * (H - mt - mb); };

  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(1);
  o << "<svg width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W << " " << H
    << "\" role=\"img\" font-family=\"sans-serif\" font-size=\"11\">\n";
  if (!spec.title.empty())
    o << "<text x=\"" << ml << "\" y=\"16\" font-size=\"12\" font-weight=\"bold\">" << htmlEscape(spec.title)
      << "</text>\n";
  // Grid and ticks.
  for (double y = y0; y <= y1 + ys * 1e-6; y += ys) {
    o << "<line x1=\"" << ml << "\" y1=\"" << Y(y) << "\" x2=\"" << W - mr << "\" y2=\"" << Y(y)
      << "\" stroke=\"#e4e4e4\"/>\n";
    o << "<text x=\"" << ml - 4 << "\" y=\"" << Y(y) + 4 << "\" text-anchor=\"end\">" << tickLabel(y, ys)
      << "</text>\n";
  }
  for (double x = x0; x <= x1 + xs * 1e-6; x += xs)
    o << "<text x=\"" << X(x) << "\" y=\"" << H - mb + 14 << "\" text-anchor=\"middle\">" << tickLabel(x, xs)
      << "</text>\n";
  o << "<rect x=\"" << ml << "\" y=\"" << mt << "\" width=\"" << W - ml - mr << "\" height=\"" << H - mt - mb
    << "\" fill=\"none\" stroke=\"#999\"/>\n";
  o << "<text x=\"" << (ml + W - mr) / 2 << "\" y=\"" << H - 6 << "\" text-anchor=\"middle\">"
    << htmlEscape(spec.x_label) << "</text>\n";
  o << "<text transform=\"translate(14," << (mt + H - mb) / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
    << htmlEscape(spec.y_label) << "</text>\n";
  // Series.
  double legend_x = ml + 8;
  for (const auto& s : spec.series) {
    const std::size_t n = std::min(s.x.size(), s.y.size());
    if (s.err.size() == n && n > 1) {
      std::ostringstream up, down;
      up.setf(std::ios::fixed);
      down.setf(std::ios::fixed);
      up.precision(1);
      down.precision(1);
      std::vector<std::pair<double, double>> lo;
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.y[i]) || !std::isfinite(s.err[i])) continue;
        up << X(s.x[i]) << "," << Y(s.y[i] + s.err[i]) << " ";
        lo.emplace_back(X(s.x[i]), Y(s.y[i] - s.err[i]));
      }
      for (auto it = lo.rbegin(); it != lo.rend(); ++it) down << it->first << "," << it->second << " ";
      if (!lo.empty())
        o << "<polygon points=\"" << up.str() << down.str() << "\" fill=\"" << s.colour
          << "\" fill-opacity=\"0.15\" stroke=\"none\"/>\n";
    }
    if (s.line && n > 1) {
      // Break the line at non-finite values.
      std::ostringstream pts;
      pts.setf(std::ios::fixed);
      pts.precision(1);
      auto flush = [&] {
        if (!pts.str().empty())
          o << "<polyline points=\"" << pts.str() << "\" fill=\"none\" stroke=\"" << s.colour
            << "\" stroke-width=\"1.5\"/>\n";
        pts.str("");
      };
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
          flush();
          continue;
        }
        pts << X(s.x[i]) << "," << Y(s.y[i]) << " ";
      }
      flush();
    }
    if (s.points)
      for (std::size_t i = 0; i < n; ++i)
        if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]))
          o << "<circle cx=\"" << X(s.x[i]) << "\" cy=\"" << Y(s.y[i]) << "\" r=\"2.2\" fill=\"" << s.colour
            << "\"/>\n";
    if (!s.name.empty()) {
      o << "<rect x=\"" << legend_x << "\" y=\"" << mt + 6 << "\" width=\"10\" height=\"10\" fill=\"" << s.colour
        << "\"/>\n<text x=\"" << legend_x + 14 << "\" y=\"" << mt + 15 << "\">" << htmlEscape(s.name) << "</text>\n";
      legend_x += 24 + 6.5 * s.name.size();
    }
  }
  o << "</svg>\n";
  return o.str();
}

std::string svgTimingBars(const std::vector<StageTiming>& timings, int width) {
  const int row = 20, ml = 110, mr = 90;
  const int H = static_cast<int>(timings.size()) * row + 10;
  double total = 0, mx = 0;
  for (const auto& t : timings) {
    total += t.seconds;
    mx = std::max(mx, t.seconds);
  }
  if (!(mx > 0)) mx = 1;
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(1);
  o << "<svg width=\"" << width << "\" height=\"" << H << "\" viewBox=\"0 0 " << width << " " << H
    << "\" role=\"img\" font-family=\"sans-serif\" font-size=\"11\">\n";
  for (std::size_t i = 0; i < timings.size(); ++i) {
    const auto& t = timings[i];
    const double y = 5 + i * row;
    const double w = t.seconds / mx * (width - ml - mr);
    o << "<text x=\"" << ml - 6 << "\" y=\"" << y + 13 << "\" text-anchor=\"end\">" << htmlEscape(t.stage)
      << "</text>\n";
    o << "<rect x=\"" << ml << "\" y=\"" << y + 2 << "\" width=\"" << std::max(w, 0.5) << "\" height=\"" << row - 6
      << "\" fill=\"" << (t.status == "done" ? "#2c7fb8" : "#bbb") << "\"/>\n";
    o << "<text x=\"" << ml + w + 6 << "\" y=\"" << y + 13 << "\">" << fmt(t.seconds, 1) << " s"
      << (total > 0 ? " (" + fmt(100 * t.seconds / total, 0) + " %)" : "") << "</text>\n";
  }
  o << "</svg>\n";
  return o.str();
}

cv::Mat renderCloudOrtho(const std::vector<Eigen::Vector3f>& xyz, const std::vector<std::array<std::uint8_t, 3>>& rgb,
                         const std::vector<std::uint8_t>& label, OrthoView view, int size_px, int splat) {
  // (u right, v up, depth towards the viewer) per view.
  auto uvd = [view](const Eigen::Vector3f& p) -> Eigen::Vector3f {
    switch (view) {
      case OrthoView::kTop: return {p.x(), p.y(), p.z()};
      case OrthoView::kBottom: return {p.x(), -p.y(), -p.z()};
      case OrthoView::kFront: return {p.x(), p.z(), -p.y()};
      case OrthoView::kSide: return {p.y(), p.z(), p.x()};
    }
    return p;
  };
  const int n = static_cast<int>(xyz.size());
  if (n == 0 || size_px < 16) {
    cv::Mat empty(std::max(size_px / 4, 16), std::max(size_px, 16), CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(empty, "empty cloud", {8, empty.rows / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0});
    return empty;
  }
  // Robust extent: 1 / 99 percentiles of u and v over a sample (stray far points are cut off).
  std::vector<float> us, vs;
  const int step = std::max(1, n / 200000);
  for (int i = 0; i < n; i += step) {
    const auto q = uvd(xyz[i]);
    us.push_back(q.x());
    vs.push_back(q.y());
  }
  auto pct = [](std::vector<float> v, double f) {
    const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(f * (v.size() - 1)));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return v[k];
  };
  const float u0 = pct(us, 0.01), u1 = pct(us, 0.99), v0 = pct(vs, 0.01), v1 = pct(vs, 0.99);
  const float span = std::max({u1 - u0, v1 - v0, 1e-3f});
  const double scale = (size_px - 20) / span;  // px per m
  const int W = std::max(32, static_cast<int>((u1 - u0) * scale) + 20);
  const int H = std::max(32, static_cast<int>((v1 - v0) * scale) + 44);
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat depth(H, W, CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
  auto draw = [&](bool cracks) {
    const int r = cracks ? splat + 1 : splat;
    for (int i = 0; i < n; ++i) {
      const bool crack = i < static_cast<int>(label.size()) && label[i] != 0;
      if (crack != cracks) continue;
      const auto q = uvd(xyz[i]);
      const int x = static_cast<int>(std::lround(10 + (q.x() - u0) * scale));
      const int y = static_cast<int>(std::lround(H - 34 - (q.y() - v0) * scale));
      cv::Vec3b c = crack ? cv::Vec3b(30, 30, 220) : cv::Vec3b(150, 150, 150);
      if (!crack && i < static_cast<int>(rgb.size()) && (rgb[i][0] | rgb[i][1] | rgb[i][2]))
        c = cv::Vec3b(rgb[i][2], rgb[i][1], rgb[i][0]);
      for (int dy = -r + 1; dy < r; ++dy)
        for (int dx = -r + 1; dx < r; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
          float& d = depth.at<float>(yy, xx);
          // Crack points are drawn over the surface they lie on (small depth bonus).
          const float dq = q.z() + (crack ? 0.01f : 0.0f);
          if (dq < d) continue;
          d = dq;
          img.at<cv::Vec3b>(yy, xx) = c;
        }
    }
  };
  draw(false);
  draw(true);
  // Scale bar: a nice length of about a fifth of the width.
  const double bar_m = niceStep(span, 5);
  const int bar_px = static_cast<int>(bar_m * scale);
  cv::line(img, {10, H - 14}, {10 + bar_px, H - 14}, {0, 0, 0}, 2);
  char txt[32];
  std::snprintf(txt, sizeof(txt), "%g mm", bar_m * 1e3);
  cv::putText(img, txt, {16 + bar_px, H - 9}, cv::FONT_HERSHEY_SIMPLEX, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  return img;
}

std::string renderReportHtml(const ReportData& d) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" << htmlEscape(d.title)
    << "</title>\n<style>" << kStyle << "</style>\n</head>\n<body>\n<main>\n";
  h << "<h1>" << htmlEscape(d.title) << "</h1>\n";
  if (!d.created.empty()) h << "<p class=\"muted\">" << htmlEscape(d.created) << "</p>\n";
  figuresTable(h, d.inputs);

  // ---- overview
  h << "<h2 id=\"overview\">Overview</h2>\n";
  figuresTable(h, d.summary);
  if (!d.overview.empty()) {
    h << "<div class=\"imgs\">\n";
    for (const auto& im : d.overview) imageFigure(h, im);
    h << "</div>\n";
  }

  // ---- 3D view and crack maps
  ViewerHtml viewer;
  if (d.viewer) {
    viewer = renderViewerHtml(*d.viewer);
    h << viewer.section;
  }
  if (!d.crack_maps.empty()) {
    h << "<h2 id=\"crackmaps\">Crack maps</h2>\n<p class=\"muted\">Per face of the member, an elevation (unrolled for "
         "cylinders and linings) with each crack in the colour and weight of its width class.</p>\n";
    for (const auto& m : d.crack_maps)
      h << "<figure class=\"crackmap\" id=\"crackmap-" << htmlEscape(m.name) << "\"><figcaption><b>" << htmlEscape(m.name)
        << "</b>" << (m.caption.empty() ? "" : ": " + htmlEscape(m.caption)) << "</figcaption>\n<div class=\"crackmap-svg\">"
        << m.svg << "</div></figure>\n";
  }

  // ---- ground truth
  if (d.gt) {
    const ReportGt& g = *d.gt;
    h << "<h2 id=\"gt\">Against the ground truth</h2>\n";
    if (!g.note.empty()) h << "<p class=\"muted\">" << htmlEscape(g.note) << "</p>\n";
    h << "<h3>Width measurement (paper table 6)</h3>\n";
    figuresTable(h, g.measurement);
    h << "<details" << (g.rows.size() <= 40 ? " open" : "") << "><summary>Table 6: " << g.rows.size()
      << " reference stations</summary>\n";
    h << "<table id=\"table6\">\n<tr><th class=\"l\">ID</th><th>Calculated (mm)</th><th>Reference (mm)</th>"
         "<th>AE (mm)</th><th>RE (%)</th><th>match distance (mm)</th><th class=\"l\">status</th></tr>\n";
    double sum_ae = 0, sum_re = 0;
    std::size_t m = 0;
    for (const auto& r : g.rows) {
      const bool ok = std::isfinite(r.calculated_mm);
      h << "<tr><td class=\"l\">" << htmlEscape(r.id) << "</td><td>" << fmt(r.calculated_mm, 3) << "</td><td>"
        << fmt(r.reference_mm, 3) << "</td><td>" << (ok ? fmt(r.ae_mm, 3) : "&ndash;") << "</td><td>"
        << (ok ? fmt(r.re_percent, 1) : "&ndash;") << "</td><td>" << fmt(r.distance_mm, 1) << "</td><td class=\"l\">"
        << htmlEscape(r.status) << "</td></tr>\n";
      if (ok) {
        sum_ae += r.ae_mm;
        sum_re += r.re_percent;
        ++m;
      }
    }
    h << "<tr><th class=\"l\">ME</th><th>&ndash;</th><th>&ndash;</th><th>" << (m ? fmt(sum_ae / m, 3) : "&ndash;")
      << "</th><th>" << (m ? fmt(sum_re / m, 1) : "&ndash;") << "</th><th></th><th class=\"l\">" << m << " of "
      << g.rows.size() << " measured</th></tr>\n</table>\n</details>\n";
    if (!g.odometry.empty()) {
      h << "<h3>Odometry</h3>\n";
      figuresTable(h, g.odometry);
    }
    if (!g.segmentation.empty()) {
      h << "<h3>Segmentation</h3>\n";
      figuresTable(h, g.segmentation);
    }
  }

  // ---- cracks
  h << "<h2 id=\"cracks\">Cracks</h2>\n";
  if (d.cracks.empty()) {
    h << "<p>No crack was found.</p>\n";
  } else {
    h << "<table id=\"inventory\">\n<tr><th>crack</th><th>length (mm)</th><th>max width (mm)</th>"
         "<th>mean width (mm)</th><th>stations measured</th><th>views</th></tr>\n";
    for (const auto& c : d.cracks)
      h << "<tr><td><a href=\"#crack" << c.id << "\">#" << c.id << "</a></td><td>" << fmt(c.length_mm, 1) << "</td><td>"
        << fmt(c.max_width_mm, 3) << "</td><td>" << fmt(c.mean_width_mm, 3) << "</td><td>" << c.stations_measured
        << " / " << c.stations.size() << "</td><td>" << c.views << "</td></tr>\n";
    h << "</table>\n";
  }
  for (const auto& c : d.cracks) {
    // One section per crack; the 3D view's crack panel copies its plot (.wplot) and best crop.
    h << "<section class=\"crack\" id=\"crack" << c.id << "\">\n<h3>Crack #" << c.id << ": " << fmt(c.length_mm, 0) << " mm long, max "
      << fmt(c.max_width_mm, 2) << " mm, mean " << fmt(c.mean_width_mm, 2) << " mm</h3>\n";
    PlotSpec p;
    p.x_label = "arc length s (mm)";
    p.y_label = "width (mm)";
    PlotSeries w;
    w.name = "measured (band: uncertainty)";
    for (const auto& s : c.stations) {
      w.x.push_back(s.s_mm);
      w.y.push_back(s.width_mm);
      w.err.push_back(s.uncertainty_mm);
    }
    p.series.push_back(w);
    if (!c.reference.empty()) {
      PlotSeries r;
      r.name = "reference";
      r.colour = "#2c7fb8";
      r.line = false;
      for (const auto& [s, v] : c.reference) {
        r.x.push_back(s);
        r.y.push_back(v);
      }
      p.series.push_back(r);
    }
    h << "<div class=\"wplot\">" << svgPlot(p) << "</div>\n";
    if (!c.crops.empty()) {
      h << "<div class=\"imgs crops\">\n";
      for (std::size_t k = 0; k < c.crops.size(); ++k)
        imageFigure(h, c.crops[k], 0, static_cast<int>(k) == c.best_crop ? "best" : nullptr);
      h << "</div>\n";
    }
    h << "<details><summary>" << c.stations.size() << " stations</summary>\n<table>\n"
      << "<tr><th>station</th><th>s (mm)</th><th>x (m)</th><th>y (m)</th><th>z (m)</th><th>width (mm)</th>"
         "<th>&plusmn; (mm)</th><th>views used / seen</th><th>best mm/px</th><th class=\"l\">status</th></tr>\n";
    for (const auto& s : c.stations)
      h << "<tr><td>" << s.id << "</td><td>" << fmt(s.s_mm, 1) << "</td><td>" << fmt(s.p_world[0], 4) << "</td><td>"
        << fmt(s.p_world[1], 4) << "</td><td>" << fmt(s.p_world[2], 4) << "</td><td>" << fmt(s.width_mm, 3)
        << "</td><td>" << fmt(s.uncertainty_mm, 3) << "</td><td>" << s.views_used << " / " << s.views_seen
        << "</td><td>" << fmt(s.footprint_mm_per_px, 3) << "</td><td class=\"l\">" << htmlEscape(s.status)
        << "</td></tr>\n";
    h << "</table>\n</details>\n</section>\n";
  }

  // ---- timings and settings
  h << "<h2 id=\"timings\">Stages and timings</h2>\n<table>\n<tr><th class=\"l\">stage</th><th class=\"l\">status</th>"
       "<th>seconds</th><th class=\"l\">detail</th></tr>\n";
  double total = 0;
  for (const auto& t : d.timings) {
    total += t.seconds;
    h << "<tr><td class=\"l\">" << htmlEscape(t.stage) << "</td><td class=\"l\">" << htmlEscape(t.status) << "</td><td>"
      << fmt(t.seconds, 1) << "</td><td class=\"l\">" << htmlEscape(t.detail) << "</td></tr>\n";
  }
  h << "<tr><th class=\"l\">total</th><th></th><th>" << fmt(total, 1) << "</th><th></th></tr>\n</table>\n";
  if (!d.timings.empty()) h << svgTimingBars(d.timings);
  if (!d.warnings.empty()) {
    h << "<h2 id=\"warnings\">Warnings</h2>\n<ul>\n";
    for (const auto& w : d.warnings) h << "<li class=\"warn\">" << htmlEscape(w) << "</li>\n";
    h << "</ul>\n";
  }
  h << "<h2 id=\"settings\">Settings</h2>\n<pre>" << htmlEscape(d.settings_yaml) << "</pre>\n";
  h << "</main>\n" << viewer.scripts << "</body>\n</html>\n";
  return h.str();
}

}  // namespace crackscan::pipeline
