// `crackscan eval trajectory`: ATE (raw and SE(3)-aligned) and RPE of a TUM trajectory (lio::evaluateTrajectory).
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "io/tum.h"
#include "lio/trajectory_eval.h"

namespace crackscan::app {
namespace {

struct EvalTrajectoryArgs {
  std::string est, gt, align = "se3", gt_order = "xyzw";
  lio::TrajectoryEvalOptions options;
  bool json = false;
};

io::TumOrder order(const std::string& s) { return s == "wxyz" ? io::TumOrder::kWxyz : io::TumOrder::kXyzw; }

nlohmann::json ateJson(const lio::AteStats& a) {
  return {{"n", a.n}, {"rmse_m", a.rmse_m}, {"mean_m", a.mean_m}, {"median_m", a.median_m}, {"max_m", a.max_m},
          {"rot_rmse_deg", a.rot_rmse_deg}};
}

void runEvalTrajectory(const EvalTrajectoryArgs& a) {
  lio::TrajectoryEvalOptions o = a.options;
  o.align_se3 = a.align == "se3";
  const lio::TrajectoryEvalResult r =
      lio::evaluateTrajectory(io::readTum(a.est), io::readTum(a.gt, order(a.gt_order)), o);
  const lio::AteStats& head = o.align_se3 ? r.ate_aligned : r.ate_raw;
  if (!a.json) {
    std::printf("matched %zu poses (%zu outside the ground truth), path %.3f m\n", r.matched, r.unmatched, r.gt_length_m);
    std::printf("ATE (%s) RMSE %.2f mm, max %.2f mm, rotation RMSE %.3f deg\n", a.align.c_str(), 1e3 * head.rmse_m,
                1e3 * head.max_m, head.rot_rmse_deg);
    std::printf("ATE raw %.2f mm, SE(3)-aligned %.2f mm\n", 1e3 * r.ate_raw.rmse_m, 1e3 * r.ate_aligned.rmse_m);
    std::printf("RPE over %.2f m: %.3f %% translation, %.4f deg/m rotation (%zu pairs)\n", r.rpe.delta_m,
                r.rpe.trans_percent, r.rpe.rot_deg_per_m, r.rpe.pairs);
    return;
  }
  std::vector<std::vector<double>> T(4, std::vector<double>(4));
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) T[i][k] = r.T_gt_est.matrix()(i, k);
  const nlohmann::json j = {
      {"est", a.est}, {"gt", a.gt}, {"align", a.align}, {"matched", r.matched}, {"unmatched", r.unmatched},
      {"gt_length_m", r.gt_length_m}, {"ate_rmse_m", head.rmse_m}, {"ate_aligned", ateJson(r.ate_aligned)},
      {"ate_raw", ateJson(r.ate_raw)},
      {"rpe", {{"delta_m", r.rpe.delta_m}, {"pairs", r.rpe.pairs}, {"trans_rmse_m", r.rpe.trans_rmse_m},
               {"trans_percent", r.rpe.trans_percent}, {"rot_deg_per_m", r.rpe.rot_deg_per_m}}},
      {"T_gt_est", T}};
  std::cout << j.dump(2) << "\n";
}

}  // namespace

void addEvalTrajectoryCommand(CLI::App& app) {
  auto* traj = evalCommand(app)->add_subcommand("trajectory", "ATE (raw and SE(3)-aligned) and RPE per metre of a TUM trajectory");
  auto a = std::make_shared<EvalTrajectoryArgs>();
  a->options.rpe_delta_m = 1.0;
  traj->add_option("--est", a->est, "estimated trajectory (TUM)")->required()->check(CLI::ExistingFile);
  traj->add_option("--gt", a->gt, "ground-truth trajectory (TUM)")->required()->check(CLI::ExistingFile);
  traj->add_option("--align", a->align, "se3 or none (which ATE is the headline; JSON has both)")
      ->check(CLI::IsMember({"se3", "none"}))
      ->capture_default_str();
  traj->add_option("--rpe-delta", a->options.rpe_delta_m, "[m] path length of the RPE windows")->capture_default_str();
  traj->add_option("--gt-order", a->gt_order, "quaternion order of --gt: xyzw (TUM) or wxyz (reference code)")
      ->check(CLI::IsMember({"xyzw", "wxyz"}))
      ->capture_default_str();
  traj->add_flag("--json", a->json, "JSON output");
  traj->callback([a] { runEvalTrajectory(*a); });
}

}  // namespace crackscan::app
