#pragma once
// The members of an inspection campaign (docs/campaign.md): one recording each, with its
// calibration and, optionally, ground truth, a previous run of the same member and its own
// pipeline options. Read from a CSV or from a folder of recordings.
#include <string>
#include <vector>

namespace crackscan::campaign {

struct CampaignMember {
  std::string id;           ///< member ID: the folder DIR/members/<id>; letters, digits, '.', '_', '-'
  std::string recording;    ///< ROS1 bag or extractor folder (absolute path)
  std::string calibration;  ///< calibration YAML
  std::string gt;           ///< optional: simulator ground-truth folder (`crackscan run --gt`)
  std::string previous;     ///< optional: a previous run of this member (a `crackscan run --out` folder)
  std::string config;       ///< optional: this member's pipeline options YAML (else the campaign's)
};

/// Throws std::invalid_argument naming `where` when `id` is empty or has a character other than
/// letters, digits, '.', '_', '-' (it names a folder and a Snakemake wildcard value), or is "." / "..".
void checkMemberId(const std::string& id, const std::string& where);

/// Reads a campaign CSV: a header with the columns `member`, `recording`, `calibration` and
/// optionally `gt`, `previous`, `config` (any order); one row per member; '#' lines and empty lines
/// skipped; fields may be double-quoted. Relative paths are taken from the CSV's folder. Whether
/// the files exist is not checked here: a missing recording fails that member only. Throws
/// std::runtime_error naming the file and line for a missing column, a bad or repeated ID, a row
/// with the wrong number of fields or an empty required field.
std::vector<CampaignMember> readMembersCsv(const std::string& path);

/// A folder of recordings: every subfolder <id>/ that holds a calibration.yaml and a recording
/// (recording.bag, or any single *.bag, or an extractor folder `recording/`) is one member, in
/// name order. A subfolder that is a `crackscan simulate` output (it has gt_body.tum) is also its
/// own ground truth. Throws std::runtime_error naming the folder when it holds no member.
std::vector<CampaignMember> membersFromFolder(const std::string& dir);

/// The CSV text of `members` (header and one row each), as readMembersCsv reads it back.
std::string membersCsv(const std::vector<CampaignMember>& members);

}  // namespace crackscan::campaign
