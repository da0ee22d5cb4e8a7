#include "campaign/members.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>

namespace crackscan::campaign {
namespace {

namespace fs = std::filesystem;

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// One CSV line into fields: commas separate, a field in double quotes may hold commas, "" is a quote.
std::vector<std::string> splitCsv(const std::string& line, const std::string& where) {
  std::vector<std::string> out;
  std::string f;
  bool quoted = false, was_quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') f += '"', ++i;
      else if (c == '"') quoted = false;
      else f += c;
    } else if (c == '"' && trim(f).empty()) {
      quoted = was_quoted = true;
      f.clear();
    } else if (c == ',') {
      out.push_back(was_quoted ? f : trim(f));
      f.clear();
      was_quoted = false;
    } else {
      f += c;
    }
  }
  if (quoted) throw std::runtime_error(where + ": unterminated quote");
  out.push_back(was_quoted ? f : trim(f));
  return out;
}

std::string quoteCsv(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string absoluteFrom(const fs::path& base, const std::string& p) {
  if (p.empty()) return p;
  const fs::path q(p);
  return (q.is_absolute() ? q : base / q).lexically_normal().string();
}

}  // namespace

void checkMemberId(const std::string& id, const std::string& where) {
  const bool ok = !id.empty() && id != "." && id != ".." && std::all_of(id.begin(), id.end(), [](unsigned char c) {
    return std::isalnum(c) || c == '.' || c == '_' || c == '-';
  });
  if (!ok)
    throw std::invalid_argument(where + ": member ID '" + id +
                                "' is not valid (letters, digits, '.', '_', '-'; it names the member's folder)");
}

std::vector<CampaignMember> readMembersCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the campaign CSV");
  const fs::path base = fs::absolute(fs::path(path)).parent_path();
  static const std::vector<std::string> kColumns = {"member", "recording", "calibration", "gt", "previous", "config"};
  std::map<std::string, std::size_t> col;
  std::vector<CampaignMember> members;
  std::set<std::string> ids;
  std::string line;
  for (std::size_t n = 1; std::getline(in, line); ++n) {
    const std::string where = path + ":" + std::to_string(n);
    if (trim(line).empty() || trim(line)[0] == '#') continue;
    const auto fields = splitCsv(line, where);
    if (col.empty()) {
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (std::find(kColumns.begin(), kColumns.end(), fields[i]) == kColumns.end())
          throw std::runtime_error(where + ": unknown column '" + fields[i] +
                                   "' (columns: member, recording, calibration, gt, previous, config)");
        if (!col.emplace(fields[i], i).second) throw std::runtime_error(where + ": column '" + fields[i] + "' twice");
      }
      for (const char* c : {"member", "recording", "calibration"})
        if (!col.count(c)) throw std::runtime_error(where + ": the header has no column '" + c + "'");
      continue;
    }
    if (fields.size() != col.size())
      throw std::runtime_error(where + ": " + std::to_string(fields.size()) + " fields, the header has " +
                               std::to_string(col.size()));
    auto get = [&](const char* c) { return col.count(c) ? fields[col.at(c)] : std::string(); };
    CampaignMember m;
    m.id = get("member");
    try {
      checkMemberId(m.id, where);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(e.what());
    }
    if (!ids.insert(m.id).second) throw std::runtime_error(where + ": member ID '" + m.id + "' appears twice");
    for (const char* c : {"recording", "calibration"})
      if (get(c).empty()) throw std::runtime_error(where + ": member '" + m.id + "' has an empty '" + c + "'");
    m.recording = absoluteFrom(base, get("recording"));
    m.calibration = absoluteFrom(base, get("calibration"));
    m.gt = absoluteFrom(base, get("gt"));
    m.previous = absoluteFrom(base, get("previous"));
    m.config = absoluteFrom(base, get("config"));
    members.push_back(m);
  }
  if (col.empty()) throw std::runtime_error(path + ": empty campaign CSV (expected a header: member,recording,calibration)");
  if (members.empty()) throw std::runtime_error(path + ": the campaign CSV has a header but no member");
  return members;
}

std::vector<CampaignMember> membersFromFolder(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw std::runtime_error(dir + ": not a folder");
  std::vector<fs::path> subs;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_directory()) subs.push_back(e.path());
  std::sort(subs.begin(), subs.end());
  std::vector<CampaignMember> members;
  for (const auto& s : subs) {
    if (!fs::exists(s / "calibration.yaml")) continue;
    std::string recording;
    if (fs::exists(s / "recording.bag")) {
      recording = (s / "recording.bag").string();
    } else if (fs::is_directory(s / "recording")) {
      recording = (s / "recording").string();
    } else {
      std::vector<fs::path> bags;
      for (const auto& e : fs::directory_iterator(s, ec))
        if (e.path().extension() == ".bag") bags.push_back(e.path());
      if (bags.size() == 1) recording = bags[0].string();
    }
    if (recording.empty()) continue;
    CampaignMember m;
    m.id = s.filename().string();
    checkMemberId(m.id, s.string());
    m.recording = fs::absolute(recording).lexically_normal().string();
    m.calibration = fs::absolute(s / "calibration.yaml").lexically_normal().string();
    if (fs::exists(s / "gt_body.tum")) m.gt = fs::absolute(s).lexically_normal().string();
    members.push_back(m);
  }
  if (members.empty())
    throw std::runtime_error(dir + ": no member (expected subfolders with calibration.yaml and recording.bag)");
  return members;
}

std::string membersCsv(const std::vector<CampaignMember>& members) {
  std::string s = "member,recording,calibration,gt,previous,config\n";
  for (const auto& m : members)
    s += quoteCsv(m.id) + "," + quoteCsv(m.recording) + "," + quoteCsv(m.calibration) + "," + quoteCsv(m.gt) + "," +
         quoteCsv(m.previous) + "," + quoteCsv(m.config) + "\n";
  return s;
}

}  // namespace crackscan::campaign
