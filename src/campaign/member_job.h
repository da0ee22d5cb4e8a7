#pragma once
// One job of the campaign workflow (`crackscan campaign member`, called by workflow/Snakefile):
// a part of one member's pipeline run as a child `crackscan run`, whose end, ok or failed, is
// written into the part's status file. A failed member is a finished job with a failed status,
// so the engine goes on with the others; an interrupted job writes nothing and is redone.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "campaign/campaign.h"
#include "campaign/process.h"

namespace crackscan::campaign {

/// The crackscan arguments (argv without the program) of one part of a member:
/// `run --recording R --calib C --out RUN [--gt G] [--config F] [--from S] [--to S]` for "all",
/// "geometry" (--to keyframes), "masks" (--from segmentation --to refinement), "measure" (--from
/// fusion); `compare --before PREV --after RUN --out DIR/compare` for "compare". Paths are
/// absolute. Throws std::invalid_argument for an unknown part.
std::vector<std::string> memberPartArgs(const Campaign& c, const CampaignMember& m, const std::string& part);

/// The status of a part that ran: "ok", or "failed" with the pipeline stage it stopped in (the
/// first stage missing from run/timings.json, "setup" when the run could not start) and the error
/// (the last error line of this attempt's log, else the exit status). Also the member, part,
/// times and peak memory, and the timings.json stage seconds.
nlohmann::json partStatusJson(const CampaignMember& m, const std::string& part, const std::string& run_dir,
                              const std::string& log_text, const ChildOutcome& outcome);

/// The status of a part that did not run because an earlier part failed: that failure, carried.
nlohmann::json carriedFailure(const nlohmann::json& earlier, const std::string& part);

struct MemberJobResult {
  nlohmann::json status;        ///< what was written (null when interrupted)
  int exit_code = 0;            ///< for the job: 0 (ok or failed member), 128 + signal when interrupted
};

/// Runs `part` of member `id` of the campaign in `campaign_dir` (its campaign.yaml) and writes the
/// part's status file atomically. A fresh "all" / "geometry" attempt empties members/<id>/run
/// first (no products of an earlier attempt survive). Throws only for a bad campaign or ID.
MemberJobResult runMemberJob(const std::string& campaign_dir, const std::string& id, const std::string& part);

}  // namespace crackscan::campaign
