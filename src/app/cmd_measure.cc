#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "core/atomic_file.h"
#include "measure/width_profile.h"

namespace crackscan::app {
namespace {

struct WidthProfilesArgs {
  std::string dir;
  std::string csv_out;
  bool json = false;
  measure::WidthProfileOptions options;
};

void runWidthProfiles(const WidthProfilesArgs& a) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(a.dir)) throw std::runtime_error(a.dir + ": not a directory");
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(a.dir))
    if (e.is_regular_file() && e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw std::runtime_error(a.dir + ": no .csv files found");

  nlohmann::json per_file = nlohmann::json::array();
  std::vector<double> err_px, err_mm;
  std::size_t skipped = 0, undetected = 0;
  std::string csv = "file,gauge_mm,gauge_px,estimate_px,estimate_mm,error_mm\n";
  for (const auto& f : files) {
    measure::GaugeProfile g;
    try {
      g = measure::readGaugeProfileCsv(f.string());
    } catch (const std::exception& e) {
      spdlog::warn("skipped: {}", e.what());
      ++skipped;
      continue;
    }
    const auto r = measure::estimateWidthFromProfile(g.intensities, a.options);
    if (!r.valid) {
      spdlog::warn("{}: no estimate ({})", f.string(), r.reason);
      ++skipped;
      continue;
    }
    if (!r.detected) ++undetected;
    const double mm = r.width_px * g.mm_per_px;
    err_px.push_back(std::abs(r.width_px - g.gauge_width_px));
    err_mm.push_back(std::abs(mm - g.gauge_width_mm));
    const auto rel = fs::relative(f, a.dir).string();
    per_file.push_back({{"file", rel}, {"gauge_mm", g.gauge_width_mm}, {"gauge_px", g.gauge_width_px},
                        {"estimate_px", r.width_px}, {"estimate_mm", mm}, {"contrast", r.contrast}, {"detected", r.detected}});
    csv += fmt::format("{},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f}\n", rel, g.gauge_width_mm,
                       g.gauge_width_px, r.width_px, mm, mm - g.gauge_width_mm);
  }
  if (err_mm.empty()) throw std::runtime_error(a.dir + ": no profile could be measured");
  const measure::WidthErrorStats st = measure::widthErrorStats(err_px, err_mm);
  nlohmann::json summary = {
      {"profiles", st.profiles},
      {"skipped", skipped},
      {"no_dip_width_zero", undetected},
      {"mae_px", st.mae_px},
      {"mae_mm", st.mae_mm},
      {"within_0.025mm", st.within_0_025mm},
      {"within_0.05mm", st.within_0_05mm},
      {"within_0.1mm", st.within_0_1mm},
      {"estimator", {{"name", "dip-area"}, {"crack_reflectance", a.options.crack_reflectance},
                     {"dip_threshold", a.options.dip_threshold}, {"dip_extension", a.options.dip_extension},
                     {"background_fraction", a.options.background_fraction}}},
      {"reference_rectangle_transform", {{"mae_px", 0.278}, {"mae_mm", 0.087}, {"within_0.025mm", 0.60},
                                         {"within_0.05mm", 0.84}, {"within_0.1mm", 0.95}}}};
  if (!a.csv_out.empty()) writeFileAtomically(a.csv_out, csv);
  if (a.json) {
    std::cout << nlohmann::json{{"summary", summary}, {"files", per_file}}.dump(2) << "\n";
  } else {
    std::cout << fmt::format(
        "{} profiles ({} skipped)\n  ours (dip area):       MAE {:.3f} px / {:.4f} mm, within 0.025/0.05/0.1 mm: {:.0f} / {:.0f} / {:.0f} %\n"
        "  rectangle transform:   MAE 0.278 px / 0.087 mm, within 0.025/0.05/0.1 mm: 60 / 84 / 95 % (data README)\n",
        st.profiles, skipped, st.mae_px, st.mae_mm, 100 * st.within_0_025mm, 100 * st.within_0_05mm,
        100 * st.within_0_1mm);
  }
}

}  // namespace

void addWidthProfilesCommand(CLI::App& app) {
  auto args = std::make_shared<WidthProfilesArgs>();
  auto& a = *args;
  auto* cmd = app.add_subcommand(
      "width-profiles",
      "Estimate crack widths from grey-level profiles (width-profiles CSV format) and compare with the gauge readings");
  cmd->add_option("dir", a.dir, "folder searched recursively for .csv profiles")->required();
  cmd->add_option("--csv", a.csv_out, "write per-file estimates to this CSV");
  cmd->add_flag("--json", a.json, "JSON output (summary + per file)");
  cmd->add_option("--crack-reflectance", a.options.crack_reflectance, "crack interior / background brightness")
      ->capture_default_str();
  cmd->add_option("--dip-threshold", a.options.dip_threshold, "dip region: fraction of the deepest dip")
      ->capture_default_str();
  cmd->add_option("--dip-extension", a.options.dip_extension, "[samples] added on each side")
      ->capture_default_str();
  cmd->callback([args] { runWidthProfiles(*args); });
}

}  // namespace crackscan::app
