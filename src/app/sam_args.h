#pragma once
// Prompt strings of `crackscan sam predict` (cmd_sam.cc).
#include <opencv2/core/types.hpp>

#include <string>
#include <vector>

#include "sam/predictor.h"

namespace crackscan::app {

/// "x,y,label;x,y,label" (label 1 = foreground, 0 = background; empty entries skipped). Throws
/// std::runtime_error naming the bad entry.
std::vector<sam::SamPoint> parsePointPrompts(const std::string& s);

/// "x0,y0,x1,y1" with x1 > x0, y1 > y0 into `box`; false when `s` is empty. Throws when malformed.
bool parseBoxPrompt(const std::string& s, cv::Rect2f* box);

}  // namespace crackscan::app
