#pragma once
// A campaign on Snakemake (docs/campaign.md): the settings, the config file the workflow reads
// (DIR/campaign.yaml), the files of each member, and the snakemake command line. The workflow
// itself is workflow/Snakefile; Snakemake schedules, caches and resumes, locally or on Slurm.
#include <string>
#include <utility>
#include <vector>

#include "campaign/members.h"

namespace crackscan::campaign {

struct CampaignOptions {
  std::string out_dir;             ///< DIR: campaign.yaml, members/<id>/{run,log.txt,status.json}, index.html/json
  std::string exe;                 ///< crackscan binary the jobs run (absolute)
  /// Program a member job runs as `crackscan run` / `compare` ("" = exe): a wrapper script
  /// (container, nice, a test double) that takes crackscan's arguments.
  std::string member_exe;
  std::string workflow_dir;        ///< folder of the Snakefile and profiles/ (the repository's workflow/)
  std::string pipeline_config;     ///< pipeline options YAML of the members without their own ("" = defaults)
  std::string previous_campaign;   ///< earlier campaign DIR: members without `previous` compare with its run
  std::string profile;             ///< "" = local; "slurm" = workflow/profiles/slurm; or a profile folder
  int jobs = 0;                    ///< jobs at once (local: members, 0 = 1; cluster: queued jobs, 0 = the profile's)
  int threads = 2;                 ///< [cores] per member run: rule threads, sbatch --cpus-per-task
  int mem_mb = 6144;               ///< [MiB] per member run: rule resources mem_mb, sbatch --mem
  int runtime_min = 120;           ///< [min] wall-time limit per member run: sbatch -t
  bool split_stages = false;       ///< three jobs per member: geometry, masks (the GPU stages), measure
  bool compare = false;            ///< `crackscan compare` with the previous run where a member has one
  /// Options of `crackscan compare` naming the earlier and the later run (from its --help).
  std::string compare_before_flag = "--before", compare_after_flag = "--after";
  std::string log_level = "info";  ///< --log-level of the member runs (their log.txt)
  bool dry_run = false;            ///< snakemake --dry-run: print the jobs, run nothing
  std::vector<std::string> snakemake_args;  ///< appended to the snakemake command line as they are
  /// Throws std::invalid_argument naming the bad field.
  void check() const;
};

/// What DIR/campaign.yaml holds: the options and the members, in order.
struct Campaign {
  CampaignOptions options;
  std::vector<CampaignMember> members;
  const CampaignMember& member(const std::string& id) const;  ///< throws naming an unknown ID
};

/// The job parts of a member: "all" (one `crackscan run`), or with split_stages "geometry"
/// (odometry..keyframes), "masks" (segmentation, refinement) and "measure" (fusion..report); then
/// "compare" where the member has a previous run and compare is on.
std::vector<std::string> memberParts(const CampaignOptions& o);

/// Files of one member, relative to the campaign DIR.
struct MemberFiles {
  std::string dir;     ///< members/<id>
  std::string run;     ///< members/<id>/run: the `crackscan run --out` folder
  std::string log;     ///< members/<id>/log.txt: the child processes' output
  std::string status;  ///< members/<id>/status.json: written when the member's run ended (ok or failed)
  /// members/<id>/parts/<part>.json (status.json for the last run part: "all" or "measure").
  std::string partStatus(const std::string& part) const;
  std::string compare_dir;  ///< members/<id>/compare: `crackscan compare --out`
};
MemberFiles memberFiles(const std::string& id);

/// Members without a `previous` run take `previous_campaign`/members/<id>/run where that run
/// finished (it has cracks.json).
void resolvePrevious(std::vector<CampaignMember>& members, const std::string& previous_campaign);

/// DIR/campaign.yaml: the Snakemake config of workflow/Snakefile (options and members).
std::string campaignYaml(const Campaign& c);
/// Reads DIR/campaign.yaml back. Throws std::runtime_error naming the file and key.
Campaign readCampaign(const std::string& dir);

/// Outputs of the members whose last attempt failed (a part status with "status": "failed"),
/// relative to DIR: passed to snakemake --forcerun so that a re-run redoes them (finished members
/// and members that never ran need no forcing: the first are done, the second are missing).
std::vector<std::string> failedTargets(const Campaign& c);

/// The snakemake command line (argv without the program) for the campaign in DIR: the
/// Snakefile, the config, --cores/--jobs, --keep-going, --rerun-incomplete, the profile, and
/// --forcerun for `force`.
std::vector<std::string> snakemakeArgs(const CampaignOptions& o, const std::vector<std::string>& force);

/// The workflow folder: $CRACKSCAN_WORKFLOW_DIR, else the source tree's workflow/ (compiled in).
std::string defaultWorkflowDir();

/// The options of `crackscan compare` that name the earlier and the later run, read from its
/// --help text: the first pair of (--before, --after), (--earlier, --later), (--a, --b),
/// (--run-a, --run-b), (--old, --new) that it lists; {"", ""} when none.
std::pair<std::string, std::string> compareRunFlags(const std::string& help_text);

/// Whether the crackscan binary `exe` has the `compare` command (`exe compare --help` succeeds and
/// names its two runs); sets the flags into `o` when it does.
bool detectCompareCommand(const std::string& exe, CampaignOptions& o);

struct CampaignRun {
  std::vector<std::string> forced;   ///< failed members' outputs that were redone (--forcerun)
  int snakemake_exit = -1;           ///< snakemake's exit status (-1: killed by a signal)
  int interrupted_by = 0;            ///< signal passed on to snakemake, 0 if none
  std::string snakemake_what;        ///< "exit status 0", ...
  double wall_s = 0;                 ///< [s] of the snakemake run
};

/// The front-end of `crackscan campaign`: writes DIR/campaign.yaml (members with their previous
/// runs resolved), finds the failed members to redo, and runs `snakemake_exe` in DIR with
/// snakemakeArgs, its output on this process's stdout/stderr. Throws for bad options or an
/// unwritable DIR; snakemake's own failure is in the result.
CampaignRun runCampaign(std::vector<CampaignMember> members, const CampaignOptions& options,
                        const std::string& snakemake_exe = "snakemake");

}  // namespace crackscan::campaign
