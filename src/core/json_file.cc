#include "core/json_file.h"

#include <fstream>
#include <stdexcept>

namespace crackscan {

nlohmann::json readJsonFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": not valid JSON (" + e.what() + ")");
  }
}

nlohmann::json readJsonFileOr(const std::string& path, nlohmann::json fallback) {
  std::ifstream in(path);
  if (!in) return fallback;
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception&) {
    return fallback;
  }
}

}  // namespace crackscan
