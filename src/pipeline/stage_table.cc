#include "pipeline/stage_table.h"

#include <stdexcept>

#include "pipeline/stages/cleaning.h"
#include "pipeline/stages/fusion.h"
#include "pipeline/stages/keyframes.h"
#include "pipeline/stages/measurement.h"
#include "pipeline/stages/odometry.h"
#include "pipeline/stages/refinement.h"
#include "pipeline/stages/report.h"
#include "pipeline/stages/segmentation.h"

namespace crackscan::pipeline {

const std::vector<StageDef>& stageTable() {
  static const std::vector<StageDef> table = {
      odometryStage(),
      cleaningStage(),
      keyframesStage(),
      segmentationStage(),
      refinementStage(),
      fusionStage(),
      measurementStage(),
      reportStage(),
  };
  return table;
}

std::size_t stageIndex(const std::string& name) {
  const auto& t = stageTable();
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i].name == name) return i;
  std::string all;
  for (const auto& d : t) all += (all.empty() ? "" : ", ") + d.name;
  throw std::invalid_argument("unknown stage '" + name + "' (stages: " + all + ")");
}

std::string stageFile(const std::string& ref) {
  const auto slash = ref.find('/');
  if (slash == std::string::npos) throw std::invalid_argument("stage file '" + ref + "': expected <stage>/<file>");
  const StageDef& d = stageTable()[stageIndex(ref.substr(0, slash))];
  const std::string file = ref.substr(slash + 1);
  for (const auto& o : d.outputs)
    if (o == file) return d.folder + "/" + file;
  throw std::invalid_argument("stage file '" + ref + "': stage '" + d.name + "' does not write " + file);
}

std::vector<std::string> optionSections() {
  std::vector<std::string> v;
  for (const auto& d : stageTable()) v.insert(v.end(), d.options_sections.begin(), d.options_sections.end());
  return v;
}

}  // namespace crackscan::pipeline
