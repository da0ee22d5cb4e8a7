#pragma once
// The odometry stage of `crackscan run` (its row: odometryStage()).
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

StageDef odometryStage();

}  // namespace crackscan::pipeline
