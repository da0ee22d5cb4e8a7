#pragma once
// The campaign index (DIR/index.json, DIR/index.html; docs/campaign.md): one row per member with
// its status, crack count, largest width, share of stations measured, odometry quality flag, the
// change since the previous campaign where known, and a link to its report; failed members with
// the stage and error they stopped with.
#include <nlohmann/json.hpp>

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "campaign/campaign.h"

namespace crackscan::campaign {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// Change of one member since its previous run.
struct MemberChange {
  bool known = false;
  std::string source;               ///< "compare" (crackscan compare), "previous run" (its cracks.json), "previous index"
  std::string previous;             ///< the previous run folder, or the previous campaign's index.json
  long cracks_before = 0;
  double max_width_before_mm = kNaN;
  long delta_cracks = 0;            ///< cracks now - cracks before
  double delta_max_width_mm = kNaN; ///< [mm] largest width now - before
  std::string compare_html;         ///< link to compare.html (relative to DIR) when compare ran
  nlohmann::json compare_summary;   ///< changes.json "summary" when compare ran (null otherwise)
  std::string compare_error;        ///< the error of a compare job that failed (parts/compare.json)
};

struct MemberRow {
  std::string id;
  std::string status = "missing";   ///< "ok", "failed", "missing" (not run yet, or interrupted)
  std::string failed_part, failed_stage, error;  ///< for a failed member
  long cracks = -1;                 ///< cracks in the inventory (-1: unknown)
  double max_width_mm = kNaN;       ///< [mm] largest crack width of the inventory
  long stations = -1, stations_measured = -1;  ///< inventory stations, and those with a width
  /// Share of stations measured: with ground truth the reference stations in view that were
  /// measured (eval.json), else the inventory stations with a width.
  double share_measured = kNaN;
  std::string share_basis;          ///< "reference stations in view" or "inventory stations"
  std::string odometry = "unknown"; ///< "ok", "flagged" (suspect or lost scans), "unknown"
  long odometry_suspect = 0, odometry_lost = 0;
  std::string report;               ///< members/<id>/run/report.html when it exists
  std::string log;                  ///< members/<id>/log.txt
  double wall_s = kNaN, cpu_s = kNaN, max_rss_mb = kNaN;
  std::vector<std::pair<std::string, double>> stage_seconds;
  MemberChange change;
};

struct CampaignIndex {
  std::string dir;                  ///< the campaign DIR
  std::vector<MemberRow> rows;      ///< in campaign order
  std::size_t ok = 0, failed = 0, missing = 0;
  std::string previous_index;       ///< the previous campaign's index.json, when one was read
};

/// The row of member `m` in the campaign folder `dir`, from its status file and run folder;
/// `previous_index` (a previous campaign's index.json, or null) gives the change where the
/// member's previous run folder has no cracks.json. Never throws for a member's bad or missing
/// files: they make it "missing" or leave figures unknown.
MemberRow memberRow(const CampaignMember& m, const std::string& dir, const nlohmann::json& previous_index);

/// Every member's row, in order, and the counts.
CampaignIndex buildIndex(const Campaign& c, const std::string& dir, const nlohmann::json& previous_index);

nlohmann::json indexJson(const CampaignIndex& index);
/// Self-contained page: counts, one table row per member (failed rows with stage and error),
/// links to the members' reports (relative, so the folder can be moved).
std::string indexHtml(const CampaignIndex& index);

/// Builds the index of the campaign in `dir` (its campaign.yaml; the previous campaign's
/// index.json when one is set) and writes index.json and index.html atomically. Returns it.
CampaignIndex writeIndex(const std::string& dir);

}  // namespace crackscan::campaign
