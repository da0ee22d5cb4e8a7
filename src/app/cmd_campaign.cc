// `crackscan campaign`: many recordings through the Snakemake workflow (workflow/Snakefile,
// src/campaign, docs/campaign.md), and the two commands its jobs run (`member`, `index`).
#include <pwd.h>
#include <unistd.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "app/commands.h"
#include "campaign/campaign.h"
#include "campaign/index.h"
#include "campaign/member_job.h"

namespace crackscan::app {
namespace {

namespace fs = std::filesystem;

struct CampaignArgs {
  std::string recordings, snakemake = "snakemake", compare = "auto";
  campaign::CampaignOptions o;
  std::string member_dir, member_id, part = "all";
};

void printIndex(const campaign::CampaignIndex& idx) {
  for (const auto& r : idx.rows) {
    if (r.status == "ok")
      std::printf("%-20s ok      %3ld cracks, largest %s mm, %s of stations measured, odometry %s\n", r.id.c_str(),
                  r.cracks, std::isfinite(r.max_width_mm) ? fmt::format("{:.2f}", r.max_width_mm).c_str() : "-",
                  std::isfinite(r.share_measured) ? fmt::format("{:.0f} %", 100 * r.share_measured).c_str() : "-",
                  r.odometry.c_str());
    else if (r.status == "failed")
      std::printf("%-20s FAILED  in stage %s: %s\n", r.id.c_str(), r.failed_stage.c_str(), r.error.c_str());
    else
      std::printf("%-20s missing (not run yet or interrupted)\n", r.id.c_str());
  }
  std::printf("%zu ok, %zu failed, %zu missing; %s\n", idx.ok, idx.failed, idx.missing,
              (fs::path(idx.dir) / "index.html").c_str());
}

void campaignCommand(CampaignArgs& a) {
  if (a.recordings.empty()) throw CLI::ValidationError("campaign", "--recordings R.csv|DIR is required");
  if (a.o.out_dir.empty()) throw CLI::ValidationError("campaign", "--out DIR is required");
  auto members = fs::is_directory(a.recordings) ? campaign::membersFromFolder(a.recordings)
                                                : campaign::readMembersCsv(a.recordings);
  std::error_code ec;
  a.o.exe = fs::read_symlink("/proc/self/exe", ec).string();
  if (ec) throw std::runtime_error("cannot read /proc/self/exe: " + ec.message());
  const std::string member_exe = a.o.member_exe.empty() ? a.o.exe : a.o.member_exe;
  const bool has_compare = a.compare != "off" && campaign::detectCompareCommand(member_exe, a.o);
  if (a.compare == "on" && !has_compare)
    throw std::runtime_error("--compare on: " + member_exe + " has no `compare` command naming its two runs");
  a.o.compare = has_compare;
  // Snakemake's Slurm executor reads $USER to guess the account.
  if (!std::getenv("USER"))
    if (const passwd* pw = getpwuid(getuid())) setenv("USER", pw->pw_name, 0);
  spdlog::info("campaign: {} members into {} ({}, {} jobs at once, {} threads each)", members.size(), a.o.out_dir,
               a.o.profile.empty() ? "local" : "profile " + a.o.profile,
               a.o.jobs > 0 ? std::to_string(a.o.jobs) : a.o.profile.empty() ? "1" : "the profile's", a.o.threads);
  const auto r = campaign::runCampaign(members, a.o, a.snakemake);
  if (!r.forced.empty())
    for (const auto& f : r.forced) spdlog::info("campaign: redoing the failed {}", f);
  spdlog::info("campaign: snakemake {} after {:.0f} s", r.snakemake_what, r.wall_s);
  if (a.o.dry_run) return;
  // Written again here so that it also lists what an interrupted or failed snakemake left missing.
  const auto idx = campaign::writeIndex(a.o.out_dir);
  printIndex(idx);
  if (r.interrupted_by) throw std::runtime_error("campaign interrupted (signal " + std::to_string(r.interrupted_by) +
                                                 "): run the same command again to finish the missing members");
  if (r.snakemake_exit != 0) throw std::runtime_error("snakemake " + r.snakemake_what + " (see its output above)");
  if (idx.failed > 0)
    throw std::runtime_error(fmt::format("{} of {} members failed (index.html names their stage and error); running "
                                         "the same command again retries them and nothing else",
                                         idx.failed, idx.rows.size()));
}

}  // namespace

void addCampaignCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("campaign", "Many recordings through the Snakemake workflow (workflow/Snakefile), "
                                             "locally or on Slurm; DIR/index.html lists every member");
  auto a = std::make_shared<CampaignArgs>();
  auto& o = a->o;
  o.workflow_dir = campaign::defaultWorkflowDir();
  cmd->add_option("--recordings", a->recordings, "campaign CSV (member,recording,calibration[,gt,previous,config]) "
                                                 "or a folder of member folders");
  cmd->add_option("--out", o.out_dir, "campaign folder: campaign.yaml, members/<id>/, index.html, index.json");
  cmd->add_option("--jobs", o.jobs, "jobs at once (local: members, default 1; with a profile: queued jobs, default "
                                    "the profile's)");
  cmd->add_option("--profile", o.profile, "Snakemake profile: 'slurm' (workflow/profiles/slurm) or a folder; "
                                          "default: run locally");
  cmd->add_option("--config", o.pipeline_config, "pipeline options YAML of every member without its own")
      ->check(CLI::ExistingFile);
  cmd->add_option("--previous", o.previous_campaign, "previous campaign folder: change per member since then")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--threads", o.threads, "cores per member run (rule threads)")->capture_default_str();
  cmd->add_option("--mem-mb", o.mem_mb, "memory per member run [MiB] (rule resources)")->capture_default_str();
  cmd->add_option("--runtime-min", o.runtime_min, "wall-time limit per member run [min]")->capture_default_str();
  cmd->add_flag("--split-stages", o.split_stages, "three jobs per member: geometry, masks (GPU stages), measure");
  cmd->add_option("--compare", a->compare, "crackscan compare with previous runs: auto (when the command exists)")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  cmd->add_option("--member-log-level", o.log_level, "--log-level of the member runs")->capture_default_str();
  cmd->add_flag("--dry-run", o.dry_run, "snakemake --dry-run: show the jobs, run nothing");
  cmd->add_option("--workflow", o.workflow_dir, "folder of the Snakefile (default: $CRACKSCAN_WORKFLOW_DIR or the "
                                                "source tree's workflow/)")->capture_default_str();
  cmd->add_option("--member-exe", o.member_exe, "program the member jobs run as `crackscan run` / `compare` "
                                                "(default: this binary; e.g. a wrapper script)");
  cmd->add_option("--snakemake", a->snakemake, "snakemake executable")->capture_default_str();
  cmd->add_option("--snakemake-arg", o.snakemake_args, "extra snakemake argument (repeat the option)")
      ->allow_extra_args(false);
  cmd->require_subcommand(0, 1);

  auto* member = cmd->add_subcommand("member", "One job of the workflow: a part of a member's run, then its status file");
  member->add_option("--campaign", a->member_dir, "campaign folder (its campaign.yaml)")->required();
  member->add_option("--id", a->member_id, "member ID")->required();
  member->add_option("--part", a->part, "all | geometry | masks | measure | compare")->capture_default_str();
  member->callback([a] {
    const auto r = campaign::runMemberJob(a->member_dir, a->member_id, a->part);
    if (r.exit_code) std::exit(r.exit_code);  // interrupted: no status, the engine redoes the job
  });
  auto* index = cmd->add_subcommand("index", "Write DIR/index.json and index.html from the members' folders");
  index->add_option("--campaign", a->member_dir, "campaign folder (its campaign.yaml)")->required();
  index->callback([a] { printIndex(campaign::writeIndex(a->member_dir)); });

  cmd->callback([a, cmd] {
    if (cmd->get_subcommands().empty()) campaignCommand(*a);
  });
}

}  // namespace crackscan::app
