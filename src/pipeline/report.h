#pragma once
// report.html: one self-contained page (images inlined as base64 PNG, plots and crack maps as
// inline SVG, the 3D view's three.js and data as inline scripts; no external reference).
// ReportData is plain data so the page can be generated and tested without running the pipeline;
// the report stage (stages/report.cc) fills it from the stage outputs.
#include <opencv2/core.hpp>

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/report_viewer.h"

namespace crackscan::pipeline {

struct ReportImage {
  std::string title;
  cv::Mat image;  ///< 8UC3 BGR or 8UC1; encoded as PNG into the page
  std::string caption;
};

/// One series of an x-y plot.
struct PlotSeries {
  std::string name;
  std::vector<double> x, y;
  std::vector<double> err;  ///< optional half-width of an error band (same length as y)
  std::string colour = "#c0392b";
  bool points = true;       ///< draw markers (else a line only)
  bool line = true;
};

struct PlotSpec {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  int width = 640, height = 240;  ///< [px]
  bool y_from_zero = true;
};

struct ReportStation {
  int id = 0;
  double s_mm = 0;
  double width_mm = 0;        ///< NaN when not measured
  double uncertainty_mm = 0;
  std::size_t views_used = 0, views_seen = 0;
  double footprint_mm_per_px = 0;
  std::array<double, 3> p_world{0, 0, 0};  ///< [m]
  std::string status;
};

struct ReportCrack {
  int id = 0;
  double length_mm = 0, max_width_mm = 0, mean_width_mm = 0;
  std::size_t stations_measured = 0, views = 0;
  std::vector<ReportStation> stations;
  std::vector<ReportImage> crops;  ///< image crops with mask overlay and measured edges
  int best_crop = 0;               ///< index of the crop the 3D view's crack panel shows
  /// Reference widths along the crack (--gt): (s_mm of the matched station, reference width).
  std::vector<std::pair<double, double>> reference;
};

/// One row of the paper's table 6.
struct GtRow {
  std::string id;           ///< reference station id (crack name / number)
  double calculated_mm = 0; ///< NaN when not measured
  double reference_mm = 0;
  double ae_mm = 0;         ///< absolute error
  double re_percent = 0;    ///< relative error
  double distance_mm = 0;   ///< reference station to the matched station
  std::string status;
};

/// A labelled figure (key, value) for the summary tables.
using Figure = std::pair<std::string, std::string>;

struct ReportGt {
  std::vector<GtRow> rows;
  std::vector<Figure> measurement;   ///< MAE, MRE, ME, share measured, position error
  std::vector<Figure> odometry;      ///< ATE etc.
  std::vector<Figure> segmentation;  ///< 2D and 3D crack IoU etc.
  std::string note;
};

struct StageTiming {
  std::string stage;
  std::string status;  ///< "done", "resumed", "handed-in", "not available"
  double seconds = 0;
  std::string detail;
  double cpu_seconds = 0;  ///< [s] process CPU during the stage
  double peak_rss_mb = 0;  ///< [MB] peak resident memory during the stage
};

/// One face's crack map (07-measurement/crackmap_<face>.svg), inlined into the page.
struct ReportCrackMap {
  std::string name;     ///< face name
  std::string svg;      ///< the SVG document's text (an XML prolog or doctype is dropped)
  std::string caption;
};

struct ReportData {
  std::string title = "crackscan report";
  std::string created;                ///< date/time text
  std::vector<Figure> inputs;         ///< recording, calibration, ...
  std::vector<Figure> summary;        ///< headline figures
  std::vector<ReportImage> overview;  ///< cloud renderings
  std::optional<ViewerData> viewer;   ///< the interactive 3D view (report_viewer.h)
  std::vector<ReportCrackMap> crack_maps;
  std::vector<ReportCrack> cracks;
  std::optional<ReportGt> gt;
  std::vector<StageTiming> timings;
  std::string settings_yaml;
  std::vector<std::string> warnings;
};

/// The whole page.
std::string renderReportHtml(const ReportData& data);

/// The <svg ...>...</svg> element of an SVG document, ready to inline into HTML (prolog, doctype
/// and comments before it dropped). Throws std::invalid_argument naming `what` when there is no
/// <svg> element, or when it holds a script, an event handler or an external reference (the page
/// must stay self-contained and inert).
std::string inlineSvg(const std::string& svg_text, const std::string& what);

/// Inline SVG line/scatter plot (no xmlns needed inside HTML; text escaped).
std::string svgPlot(const PlotSpec& spec);
/// Horizontal bar chart of stage times.
std::string svgTimingBars(const std::vector<StageTiming>& timings, int width = 640);

std::string htmlEscape(const std::string& s);
std::string base64Encode(const std::vector<unsigned char>& bytes);
/// "data:image/png;base64,..." of an 8-bit image.
std::string pngDataUri(const cv::Mat& image);

/// View directions of the overview renderings.
enum class OrthoView { kTop, kFront, kSide, kBottom };

/// Orthographic rendering of a cloud with a z-buffer (nearest point wins per pixel, splatted to
/// `splat` px): colour from `rgb` (may be empty: grey), crack points (`label` != 0) drawn in red
/// over the others. Long side `size_px`. Returns 8UC3 BGR with a scale bar.
cv::Mat renderCloudOrtho(const std::vector<Eigen::Vector3f>& xyz, const std::vector<std::array<std::uint8_t, 3>>& rgb,
                         const std::vector<std::uint8_t>& label, OrthoView view, int size_px, int splat = 1);

}  // namespace crackscan::pipeline
