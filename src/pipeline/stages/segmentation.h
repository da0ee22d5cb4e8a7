#pragma once
// The segmentation stage of `crackscan run` (its row: segmentationStage()).
#include "pipeline/stage_table.h"

namespace crackscan::pipeline {

StageDef segmentationStage();

}  // namespace crackscan::pipeline
