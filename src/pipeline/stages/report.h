#pragma once
// The report stage of `crackscan run` (its row: reportStage()).
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

StageDef reportStage();

}  // namespace crackscan::pipeline
