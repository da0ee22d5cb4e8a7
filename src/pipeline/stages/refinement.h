#pragma once
// The refinement stage of `crackscan run` (its row: refinementStage()).
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

StageDef refinementStage();

}  // namespace crackscan::pipeline
