#include <algorithm>
#include <cmath>

#include "bench_scenes/results.h"

namespace crackscan::bench {
namespace {

double ratio(std::size_t a, std::size_t b) { return b ? static_cast<double>(a) / b : kNaN; }

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

double offCrackShare(const SceneResult& r) { return ratio(r.stations_off_crack, r.stations_measured); }
double wideFoundShare(const SceneResult& r) { return ratio(r.wide_found, r.wide_cracks); }
double hairlineRecall(const SceneResult& r) { return ratio(r.hairline_found, r.hairline_cracks); }

Aggregate aggregate(const std::vector<SceneResult>& results, const std::string& name, bool evaluation) {
  Aggregate a;
  a.name = name;
  std::vector<double> ate, share;
  double sum_ae = 0, sum_re = 0;
  std::vector<double> class_ae, class_re;
  std::vector<std::string> not_eval;
  for (const auto& r : results) {
    (r.scene.evaluation() ? a.evaluation_scenes : a.other_scenes).push_back(r.scene.id);
    if (!r.scene.evaluation()) not_eval.push_back(r.scene.id);
    if (!r.ok) {
      ++a.failed;
      continue;
    }
    ++a.scenes;
    ++a.members[r.member];
    ate.push_back(r.ate_mm);
    share.push_back(r.share_measured);
    if (std::isfinite(r.ate_mm) && (!std::isfinite(a.worst_ate_mm) || r.ate_mm > a.worst_ate_mm)) {
      a.worst_ate_mm = r.ate_mm;
      a.worst_ate_scene = r.scene.id;
    }
    a.in_view += r.in_view;
    a.measured_in_view += r.measured_in_view;
    // Pooled errors: every matched station of every scene weighs the same.
    a.matched_measured += r.matched_measured;
    if (r.matched_measured) sum_ae += r.mae_mm * r.matched_measured, sum_re += r.mean_re * r.matched_measured;
    a.stations_measured += r.stations_measured;
    a.stations_off_crack += r.stations_off_crack;
    a.wide_cracks += r.wide_cracks;
    a.wide_found += r.wide_found;
    a.hairline_cracks += r.hairline_cracks;
    a.hairline_found += r.hairline_found;
    for (std::size_t k = 0; k < r.classes.size(); ++k) {
      if (a.classes.size() <= k) {
        a.classes.push_back(WidthClassFigures{r.classes[k].lo_mm, r.classes[k].hi_mm, 0, 0, 0, kNaN, kNaN});
        class_ae.push_back(0);
        class_re.push_back(0);
      }
      auto& c = a.classes[k];
      c.in_view += r.classes[k].in_view;
      c.measured_in_view += r.classes[k].measured_in_view;
      c.measured += r.classes[k].measured;
      if (r.classes[k].measured) {
        class_ae[k] += r.classes[k].mae_mm * r.classes[k].measured;
        class_re[k] += r.classes[k].mean_re * r.classes[k].measured;
      }
    }
  }
  a.median_ate_mm = median(ate);
  a.median_share_measured = median(share);
  a.pooled_share_measured = ratio(a.measured_in_view, a.in_view);
  a.pooled_mae_mm = a.matched_measured ? sum_ae / a.matched_measured : kNaN;
  a.pooled_mean_re = a.matched_measured ? sum_re / a.matched_measured : kNaN;
  a.pooled_off_crack_share = ratio(a.stations_off_crack, a.stations_measured);
  for (std::size_t k = 0; k < a.classes.size(); ++k)
    if (a.classes[k].measured) {
      a.classes[k].mae_mm = class_ae[k] / a.classes[k].measured;
      a.classes[k].mean_re = class_re[k] / a.classes[k].measured;
    }
  if (evaluation && !not_eval.empty()) {
    a.non_evaluation_seeds = true;
    std::string ids;
    for (const auto& id : not_eval) ids += (ids.empty() ? "" : ", ") + id;
    a.warnings.push_back("aggregate '" + name + "' is an evaluation aggregate but holds scenes without an evaluation "
                         "seed (>= " + std::to_string(kFirstEvaluationSeed) + "): " + ids +
                         "; seeds 0-999 are for training and tuning, so these figures are not evaluation figures");
  }
  return a;
}

std::vector<Aggregate> aggregateBench(const std::vector<SceneResult>& results) {
  std::vector<SceneResult> eval, train, preset;
  for (const auto& r : results) {
    const std::string s = r.scene.split();
    (s == "evaluation" ? eval : s == "training" ? train : preset).push_back(r);
  }
  std::vector<Aggregate> out;
  out.push_back(aggregate(results, "all", !eval.empty()));
  const int splits = !eval.empty() + !train.empty() + !preset.empty();
  if (splits > 1) {
    if (!eval.empty()) out.push_back(aggregate(eval, "evaluation", true));
    if (!train.empty()) out.push_back(aggregate(train, "training", false));
    if (!preset.empty()) out.push_back(aggregate(preset, "preset", false));
  }
  return out;
}

}  // namespace crackscan::bench
