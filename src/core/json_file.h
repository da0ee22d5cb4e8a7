#pragma once
// JSON files read by the stages, the benchmark, the campaign and the comparison.
#include <nlohmann/json.hpp>

#include <string>

namespace crackscan {

/// Parses a JSON file; throws std::runtime_error "<path>: cannot open" or
/// "<path>: not valid JSON (<parser message>)".
nlohmann::json readJsonFile(const std::string& path);

/// The same, but `fallback` for a missing or unparsable file: for files that another process may
/// not have written (yet), such as a campaign member's status.
nlohmann::json readJsonFileOr(const std::string& path, nlohmann::json fallback = nullptr);

}  // namespace crackscan
