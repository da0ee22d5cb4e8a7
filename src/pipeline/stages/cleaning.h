#pragma once
// The cleaning stage of `crackscan run` (its row: cleaningStage()).
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

StageDef cleaningStage();

}  // namespace crackscan::pipeline
