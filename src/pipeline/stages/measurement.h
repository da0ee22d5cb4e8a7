#pragma once
// The measurement stage of `crackscan run` (its row: measurementStage()).
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

StageDef measurementStage();

}  // namespace crackscan::pipeline
