// `crackscan compare`: two runs of the same member, B registered onto A, cracks matched, growth
// (monitor::compareRuns); `crackscan eval compare`: its figures against the simulator's change
// truth (monitor::evaluateCompare). docs/monitoring.md.
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "core/atomic_file.h"
#include "monitor/compare.h"
#include "monitor/compare_eval.h"

namespace crackscan::app {
namespace {

struct CompareArgs {
  std::string before, after, out, truth;
  bool json = false;
  monitor::CompareOptions options;
};

struct EvalCompareArgs {
  std::string compare, truth, gt_a, gt_b;
  bool json = false;
  monitor::CompareEvalOptions options;
};

void printEval(const nlohmann::json& e) {
  const auto& r = e["registration"];
  std::cout << fmt::format("registration error on the member: RMS {:.2f} mm, max {:.2f} mm ({:.3f} deg, {:.2f} mm); "
                           "quality {}, residual {:.2f} mm\n",
                           r["rms_error_mm"].get<double>(), r["max_error_mm"].get<double>(),
                           r["rotation_error_deg"].get<double>(), r["translation_error_mm"].get<double>(),
                           r["quality"].get<std::string>(), r["residual_rms_mm"].get<double>());
  const auto& w = e["width_change"];
  std::cout << fmt::format("width change: MAE {:.3f} mm over {} station pairs (median {:.3f}, bias {:+.3f} mm)\n",
                           w["mae_mm"].get<double>(), w["pairs"].get<std::size_t>(),
                           w["median_abs_error_mm"].get<double>(), w["bias_mm"].get<double>());
  const auto& x = e["extensions"];
  std::cout << fmt::format("extensions > 10 mm: {} true ends, {} found, {} within {} mm\n",
                           x["truth_ends"].get<std::size_t>(), x["found"].get<std::size_t>(),
                           x["within_tolerance"].get<std::size_t>(), x["tolerance_mm"].get<double>());
  for (const auto& end : x["ends"])
    std::cout << fmt::format("  {} {}: true {:.1f} mm, {}\n", end["crack"].get<std::string>(),
                             end["end"].get<std::string>(), end["truth_mm"].get<double>(),
                             end.contains("measured_mm")
                                 ? fmt::format("measured {:.1f} mm ({}), A's end {:.1f} mm from the true end",
                                               end["measured_mm"].get<double>(),
                                               end["found"].get<bool>() ? "significant" : "not significant",
                                               end["a_end_to_true_end_mm"].get<double>())
                                 : end["note"].get<std::string>());
  const auto& n = e["new_cracks"];
  std::cout << fmt::format("new cracks (max width >= 0.2 mm): {} of {} listed new\n", n["listed_new"].get<std::size_t>(),
                           n["required"].get<std::size_t>());
  for (const auto& c : n["cracks"])
    std::cout << fmt::format("  {} ({:.2f} mm): {}\n", c["crack"].get<std::string>(), c["width_max_mm"].get<double>(),
                             c["listed_as"].get<std::string>());
  std::cout << fmt::format("new look-alikes listed new: {}\n", e["new_lookalikes"]["listed_new"].get<std::size_t>());
  std::cout << fmt::format("cracks truly grown listed grown: {} of {}\n",
                           e["grown_cracks"]["listed_grown"].get<std::size_t>(),
                           e["grown_cracks"]["truth"].get<std::size_t>());
  const auto& f = e["false_alarms"];
  std::cout << fmt::format("false alarms: {} of {} listed cracks ({:.1f} % per crack; {} of them listed new on a crack "
                           "that existed, which A's run had not detected there)\n",
                           f["false_alarms"].get<std::size_t>(), f["groups_listed"].get<std::size_t>(),
                           100 * f["rate_per_crack"].get<double>(), f["of_which_new_on_existing_crack"].get<std::size_t>());
}

void runCompare(const CompareArgs& a) {
  const monitor::RunData ra = monitor::readRun(a.before), rb = monitor::readRun(a.after);
  if (!a.json)
    spdlog::info("comparing {} ({} cracks, {} points) with {} ({} cracks, {} points)", a.before,
                 ra.inventory.cracks.size(), ra.cloud.size(), a.after, rb.inventory.cracks.size(), rb.cloud.size());
  const monitor::CompareResult r = monitor::compareRuns(ra, rb, a.options);
  monitor::writeCompareOutputs(r, ra, rb, a.options, a.out);
  const auto& g = r.registration;
  if (g.quality != "good") spdlog::warn("registration quality {}: {}", g.quality, fmt::join(g.notes, "; "));
  nlohmann::json summary = {{"registration_quality", g.quality}, {"rms_mm", 1e3 * g.rms_m},
                            {"overlap", g.overlap},             {"grown", r.grown},
                            {"new", r.new_cracks},              {"vanished", r.vanished},
                            {"unchanged", r.unchanged},         {"groups", r.changes.size()},
                            {"out", a.out}};
  if (!a.truth.empty()) {
    const nlohmann::json e = monitor::evaluateCompare(a.out, a.truth, "", "", monitor::CompareEvalOptions{});
    writeFileAtomically((std::filesystem::path(a.out) / "compare_eval.json").string(), e.dump(1) + "\n");
    summary["eval"] = e;
    if (!a.json) printEval(e);
  }
  if (a.json) {
    std::cout << summary.dump(2) << "\n";
    return;
  }
  std::cout << fmt::format("registration {} ({} start): residual RMS {:.2f} mm, overlap {:.0f} %\n", g.quality,
                           g.coarse_method, 1e3 * g.rms_m, 100 * g.overlap);
  std::cout << fmt::format("{} groups: {} grown, {} new, {} vanished, {} unchanged\n", r.changes.size(), r.grown,
                           r.new_cracks, r.vanished, r.unchanged);
  for (const auto& c : r.changes) {
    if (c.status == "unchanged" || c.status == "new-unconfirmed") continue;
    std::cout << fmt::format("  group {} {} ({}): A [{}] B [{}], median width change {:+.3f} mm", c.group, c.status,
                             c.match.kind, fmt::join(c.match.a, ","), fmt::join(c.match.b, ","),
                             c.growth.median_change_mm);
    for (const auto& e : c.growth.ends)
      if (e.significant) std::cout << fmt::format(", {} {} {:+.0f} mm", e.a_crack, e.at_start ? "start" : "end", e.change_mm);
    std::cout << "\n";
  }
  std::cout << "wrote " << a.out << "/changes.json, changes.csv, compare.html\n";
}

}  // namespace

void addCompareCommand(CLI::App& app) {
  auto a = std::make_shared<CompareArgs>();
  auto* c = app.add_subcommand("compare", "Compare two inspections of the same member: registration, crack changes, growth");
  c->add_option("--before", a->before, "run folder of the earlier inspection (A; crackscan run --out)")
      ->required()
      ->check(CLI::ExistingDirectory);
  c->add_option("--after", a->after, "run folder of the later inspection (B)")->required()->check(CLI::ExistingDirectory);
  c->add_option("--out", a->out, "output folder: changes.json, changes.csv, compare.html")->required();
  c->add_option("--truth", a->truth, "simulator change.json (simulate --epoch K): also evaluate (compare_eval.json)")
      ->check(CLI::ExistingFile);
  c->add_option("--sigmas", a->options.growth.sigmas, "a change is significant beyond this many combined sigmas")
      ->capture_default_str();
  c->add_option("--width-sigma-floor-mm", a->options.growth.width_sigma_floor_mm,
                "[mm] least 1-sigma of one station width")
      ->capture_default_str();
  c->add_option("--end-sigma-mm", a->options.growth.end_sigma_mm, "[mm] 1-sigma of a crack end position")
      ->capture_default_str();
  c->add_option("--match-distance-mm", a->options.matching.max_distance_mm, "[mm] cracks closer than this can match")
      ->capture_default_str();
  c->add_option("--ransac-iterations", a->options.registration.ransac_iterations,
                "coarse registration RANSAC iterations (0: principal axes and identity starts only)")
      ->capture_default_str();
  c->add_flag("--json", a->json, "print the summary as JSON");
  c->callback([a] { runCompare(*a); });

  auto e = std::make_shared<EvalCompareArgs>();
  auto* ec = evalCommand(app)->add_subcommand("compare", "Figures of a compare result against the simulator's change truth");
  ec->add_option("--compare", e->compare, "compare output folder (changes.json)")->required()->check(CLI::ExistingDirectory);
  ec->add_option("--truth", e->truth, "change.json of crackscan simulate --epoch K")->required()->check(CLI::ExistingFile);
  ec->add_option("--gt-a", e->gt_a, "GT folder of the before run (default: from its manifest)")->check(CLI::ExistingDirectory);
  ec->add_option("--gt-b", e->gt_b, "GT folder of the after run (default: from its manifest)")->check(CLI::ExistingDirectory);
  ec->add_option("--align", e->options.align, "run world -> scene frame: se3 (trajectory fit) or first")
      ->check(CLI::IsMember({"se3", "first"}))
      ->capture_default_str();
  ec->add_flag("--json", e->json, "JSON output");
  ec->callback([e] {
    const nlohmann::json j = monitor::evaluateCompare(e->compare, e->truth, e->gt_a, e->gt_b, e->options);
    writeFileAtomically((std::filesystem::path(e->compare) / "compare_eval.json").string(), j.dump(1) + "\n");
    if (e->json) std::cout << j.dump(2) << "\n";
    else printEval(j);
  });
}

}  // namespace crackscan::app
