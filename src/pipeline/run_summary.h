#pragma once
// What `crackscan run` and `crackscan demo` print after a run: the stage timings and products, the
// per-crack width table and, with ground truth, the condensed table 6.
#include <string>

#include "pipeline/pipeline.h"

namespace crackscan::pipeline {

/// The stage table with times and the product paths; with `json` one JSON object instead.
std::string resultText(const RunResult& result, bool json);

/// --profile: per stage wall, CPU, CPU / wall and peak memory, then the `top` sub-steps by wall time.
std::string profileText(const RunResult& result, std::size_t top = 20);

/// The per-crack table of <out>/cracks.json and, when `gt_dir` is given and the report stage
/// evaluated the run (08-report/eval.json), the widths against the ground truth per reference crack.
std::string tablesText(const std::string& out_dir, const std::string& gt_dir);

}  // namespace crackscan::pipeline
