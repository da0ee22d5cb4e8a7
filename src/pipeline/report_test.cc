#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <string>
#include <vector>

#include "pipeline/report.h"

namespace crackscan::pipeline {
namespace {

/// Minimal XML well-formedness check: every tag closes in order, attributes are quoted, no stray
/// '<' or '&' in text. Returns "" or what is wrong.
std::string xmlProblem(const std::string& x) {
  std::vector<std::string> stack;
  std::size_t i = 0;
  while (i < x.size()) {
    if (x[i] == '&') {
      const std::size_t semi = x.find(';', i);
      if (semi == std::string::npos || semi - i > 8) return "bare & at " + std::to_string(i);
      i = semi + 1;
      continue;
    }
    if (x[i] != '<') {
      ++i;
      continue;
    }
    const std::size_t end = x.find('>', i);
    if (end == std::string::npos) return "unterminated tag";
    std::string tag = x.substr(i + 1, end - i - 1);
    if (tag.find('<') != std::string::npos) return "'<' inside a tag: " + tag;
    if (!tag.empty() && tag[0] == '/') {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) return "mismatched </" + name + ">";
      stack.pop_back();
    } else {
      const bool self = !tag.empty() && tag.back() == '/';
      const std::string name = tag.substr(0, tag.find_first_of(" /\n"));
      // Attribute values must be quoted: count quotes.
      if (std::count(tag.begin(), tag.end(), '"') % 2) return "unbalanced quotes in <" + tag + ">";
      if (!self) stack.push_back(name);
    }
    i = end + 1;
  }
  return stack.empty() ? "" : "unclosed <" + stack.back() + ">";
}

std::vector<std::string> svgBlocks(const std::string& html) {
  std::vector<std::string> out;
  std::size_t p = 0;
  while ((p = html.find("<svg", p)) != std::string::npos) {
    const std::size_t e = html.find("</svg>", p);
    if (e == std::string::npos) break;
    out.push_back(html.substr(p, e + 6 - p));
    p = e + 6;
  }
  return out;
}

ReportData tinyReport() {
  ReportData d;
  d.title = "test <report> & co";
  d.inputs = {{"recording", "rec.bag"}};
  d.summary = {{"cracks", "1"}};
  cv::Mat img(40, 60, CV_8UC3, cv::Scalar(10, 200, 30));
  d.overview.push_back({"top view", img, "caption"});
  ReportCrack c;
  c.id = 3;
  c.length_mm = 120;
  c.max_width_mm = 0.8;
  c.mean_width_mm = 0.5;
  c.stations_measured = 3;
  c.views = 4;
  for (int k = 0; k < 4; ++k) {
    ReportStation s;
    s.id = k;
    s.s_mm = 10 * k;
    s.width_mm = k == 2 ? NAN : 0.4 + 0.1 * k;
    s.uncertainty_mm = 0.02;
    s.status = k == 2 ? "too-coarse" : "measured";
    c.stations.push_back(s);
  }
  c.reference = {{0, 0.42}, {10, 0.5}};
  c.crops.push_back({"station 1", img, "crop"});
  d.cracks.push_back(c);
  ReportGt g;
  g.rows = {{"C1 #0", 0.40, 0.42, 0.02, 4.76, 1.2, "measured"}, {"C1 #1", NAN, 0.5, 0, 0, NAN, "too-coarse"}};
  g.measurement = {{"MAE", "0.02 mm"}};
  g.odometry = {{"ATE", "2 mm"}};
  g.segmentation = {{"IoU", "0.5"}};
  d.gt = g;
  d.timings = {{"odometry", "done", 12.5, "120 scans"}, {"report", "done", 1.0, ""}};
  d.settings_yaml = "fusion:\n  top_views: 5  # <views>\n";
  d.warnings = {"something <odd>"};
  return d;
}

TEST(Report, ContainsTablesPlotsAndImages) {
  const std::string h = renderReportHtml(tinyReport());
  EXPECT_EQ(h.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_NE(h.find("id=\"table6\""), std::string::npos);
  EXPECT_NE(h.find("id=\"inventory\""), std::string::npos);
  EXPECT_NE(h.find("<th class=\"l\">ME</th>"), std::string::npos);
  EXPECT_NE(h.find("AE (mm)"), std::string::npos);
  EXPECT_NE(h.find("RE (%)"), std::string::npos);
  EXPECT_NE(h.find("C1 #0"), std::string::npos);
  EXPECT_NE(h.find("Odometry"), std::string::npos);
  EXPECT_NE(h.find("Segmentation"), std::string::npos);
  EXPECT_NE(h.find("Crack #3"), std::string::npos);
  EXPECT_NE(h.find("120 scans"), std::string::npos);
  EXPECT_NE(h.find("data:image/png;base64,"), std::string::npos);
  EXPECT_EQ(svgBlocks(h).size(), 2u);  // width plot + timing bars
  // Escaped, not raw.
  EXPECT_NE(h.find("test &lt;report&gt; &amp; co"), std::string::npos);
  EXPECT_EQ(h.find("<odd>"), std::string::npos);
  EXPECT_EQ(h.find("<views>"), std::string::npos);
}

TEST(Report, IsSelfContained) {
  const std::string h = renderReportHtml(tinyReport());
  EXPECT_EQ(h.find("http://"), std::string::npos);
  EXPECT_EQ(h.find("https://"), std::string::npos);
  EXPECT_EQ(h.find("<script"), std::string::npos);
  EXPECT_EQ(h.find("<link"), std::string::npos);
  // Every src= is a data URI.
  const std::regex src("src=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(h.begin(), h.end(), src); it != std::sregex_iterator(); ++it)
    EXPECT_EQ((*it)[1].str().rfind("data:image/png;base64,", 0), 0u) << (*it)[1].str().substr(0, 40);
}

TEST(Report, SvgAndPageAreWellFormed) {
  const std::string h = renderReportHtml(tinyReport());
  for (const auto& s : svgBlocks(h)) EXPECT_EQ(xmlProblem(s), "") << s.substr(0, 200);
  // The body (without the doctype and the void <meta>/<img> tags) balances too.
  std::string body = h.substr(h.find("<main>"), h.find("</main>") + 7 - h.find("<main>"));
  body = std::regex_replace(body, std::regex("<img [^>]*>"), "");
  EXPECT_EQ(xmlProblem(body), "");
  // A plot with NaNs, one point, no data, and error bands.
  PlotSpec p;
  p.title = "w < 1 & more";
  p.series.push_back({"a", {0, 1, 2}, {0.1, NAN, 0.3}, {0.01, 0.01, 0.01}, "#000", true, true});
  p.series.push_back({"b", {5}, {2}, {}, "#f00", true, false});
  EXPECT_EQ(xmlProblem(svgPlot(p)), "");
  EXPECT_EQ(xmlProblem(svgPlot(PlotSpec{})), "");
  EXPECT_EQ(xmlProblem(svgTimingBars({})), "");
}

TEST(Report, Base64AndEscape) {
  auto b = [](const std::string& s) { return base64Encode(std::vector<unsigned char>(s.begin(), s.end())); };
  EXPECT_EQ(b(""), "");
  EXPECT_EQ(b("f"), "Zg==");
  EXPECT_EQ(b("fo"), "Zm8=");
  EXPECT_EQ(b("foo"), "Zm9v");
  EXPECT_EQ(b("foobar"), "Zm9vYmFy");
  EXPECT_EQ(htmlEscape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
  const std::string uri = pngDataUri(cv::Mat(4, 4, CV_8UC1, cv::Scalar(7)));
  EXPECT_EQ(uri.rfind("data:image/png;base64,iVBORw0KGgo", 0), 0u);  // PNG signature
}

TEST(Report, OrthoRenderingShowsCracksInRed) {
  // A 0.2 x 0.1 m plane of grey points with a crack line along x at y = 0.05.
  std::vector<Eigen::Vector3f> xyz;
  std::vector<std::array<std::uint8_t, 3>> rgb;
  std::vector<std::uint8_t> label;
  for (int i = 0; i <= 200; ++i)
    for (int j = 0; j <= 100; ++j) {
      xyz.emplace_back(i * 0.001f, j * 0.001f, 0.0f);
      rgb.push_back({100, 100, 100});
      label.push_back(j == 50);
    }
  const cv::Mat top = renderCloudOrtho(xyz, rgb, label, OrthoView::kTop, 300);
  ASSERT_EQ(top.type(), CV_8UC3);
  EXPECT_LE(std::max(top.cols, top.rows), 340);
  int red = 0, grey = 0;
  for (int y = 0; y < top.rows; ++y)
    for (int x = 0; x < top.cols; ++x) {
      const auto c = top.at<cv::Vec3b>(y, x);
      red += c[2] > 200 && c[1] < 60;
      grey += c[0] == 100 && c[1] == 100 && c[2] == 100;
    }
  EXPECT_GT(red, 200);  // a line across the 280 px wide plane
  EXPECT_GT(grey, 10000);
  // Side view of a flat plane is a thin strip; empty clouds do not throw.
  const cv::Mat side = renderCloudOrtho(xyz, rgb, label, OrthoView::kFront, 300);
  EXPECT_FALSE(side.empty());
  EXPECT_FALSE(renderCloudOrtho({}, {}, {}, OrthoView::kTop, 300).empty());
}

TEST(Report, InlineSvgKeepsTheElementAndRefusesActiveOrExternalContent) {
  const std::string doc =
      "<?xml version=\"1.0\"?>\n<!DOCTYPE svg PUBLIC \"-//W3C//DTD SVG 1.1//EN\" \"x.dtd\">\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\"><defs><marker id=\"m\"/></defs>"
      "<path d=\"M0 0L9 9\" marker-end=\"url(#m)\" stroke=\"#d7191c\"/><text x=\"1\" y=\"9\">C1 0.3 mm</text></svg>\n";
  const std::string svg = inlineSvg(doc, "crackmap_top.svg");
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_EQ(svg.substr(svg.size() - 6), "</svg>");
  EXPECT_EQ(svg.find("<?xml"), std::string::npos);
  EXPECT_EQ(xmlProblem(svg), "");
  EXPECT_NO_THROW(inlineSvg("<svg><image href=\"data:image/png;base64,AAAA\"/></svg>", "a"));
  auto refuses = [](const std::string& text, const std::string& why) {
    try {
      inlineSvg(text, "face.svg");
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::invalid_argument& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind("face.svg: ", 0), 0u) << m;
      EXPECT_NE(m.find(why), std::string::npos) << m;
    }
  };
  refuses("<p>no svg here</p>", "no <svg> element");
  refuses("<svg><script>alert(1)</script></svg>", "<script>");
  refuses("<svg><rect onclick=\"x()\" width=\"1\"/></svg>", "event handler");
  refuses("<svg><image href=\"http://example.org/a.png\"/></svg>", "external reference");
  refuses("<svg><use xlink:href=\"other.svg#a\"/></svg>", "external reference");
  refuses("<svg><rect style=\"fill:url(http://x/y)\"/></svg>", "external reference");
  // Words that merely contain "on" or "href" are text, not attributes.
  EXPECT_NO_THROW(inlineSvg("<svg><text>crack on top face, hrefs</text></svg>", "b"));
}

TEST(Report, CrackMapsSectionOnlyWhenThereAreMaps) {
  ReportData d = tinyReport();
  EXPECT_EQ(renderReportHtml(d).find("id=\"crackmaps\""), std::string::npos);
  d.crack_maps.push_back({"top", "<svg width=\"20\" height=\"10\"><path d=\"M0 0L20 10\" stroke=\"#000\"/></svg>",
                          "cracks 2"});
  d.crack_maps.push_back({"soffit <b>", "<svg width=\"20\" height=\"10\"></svg>", ""});
  const std::string h = renderReportHtml(d);
  const std::size_t sec = h.find("<h2 id=\"crackmaps\">Crack maps</h2>");
  ASSERT_NE(sec, std::string::npos);
  EXPECT_LT(sec, h.find("id=\"cracks\""));  // before the crack inventory
  EXPECT_NE(h.find("id=\"crackmap-top\""), std::string::npos);
  EXPECT_NE(h.find("<b>top</b>: cracks 2"), std::string::npos);
  EXPECT_NE(h.find("soffit &lt;b&gt;"), std::string::npos);  // the name is escaped
  EXPECT_EQ(svgBlocks(h).size(), 4u);                         // 2 maps + width plot + timing bars
}

}  // namespace
}  // namespace crackscan::pipeline
