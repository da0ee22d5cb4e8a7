#include "app/sam_args.h"

#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace crackscan::app {

std::vector<sam::SamPoint> parsePointPrompts(const std::string& s) {
  std::vector<sam::SamPoint> pts;
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ';')) {
    if (tok.find_first_not_of(" \t") == std::string::npos) continue;
    double x, y;
    int label;
    char c1, c2, extra;
    std::istringstream ts(tok);
    if (!(ts >> x >> c1 >> y >> c2 >> label) || c1 != ',' || c2 != ',' || (ts >> extra) || (label != 0 && label != 1))
      throw std::runtime_error("sam predict: bad --points entry '" + tok + "' (expected x,y,label with label 0 or 1)");
    pts.push_back({cv::Point2f(static_cast<float>(x), static_cast<float>(y)), label});
  }
  return pts;
}

bool parseBoxPrompt(const std::string& s, cv::Rect2f* box) {
  if (s.empty()) return false;
  float x0, y0, x1, y1;
  if (std::sscanf(s.c_str(), "%f,%f,%f,%f", &x0, &y0, &x1, &y1) != 4 || x1 <= x0 || y1 <= y0)
    throw std::runtime_error("sam predict: bad --box '" + s + "' (expected x0,y0,x1,y1 with x1>x0, y1>y0)");
  *box = cv::Rect2f(cv::Point2f(x0, y0), cv::Point2f(x1, y1));
  return true;
}

}  // namespace crackscan::app
