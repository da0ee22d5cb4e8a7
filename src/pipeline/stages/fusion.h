#pragma once
// The fusion stage of `crackscan run` (its row: fusionStage()).
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

StageDef fusionStage();

}  // namespace crackscan::pipeline
