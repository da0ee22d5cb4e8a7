#pragma once
// The stages of `crackscan run` as one table. Each row names the stage, its output folder inside
// --out, the files it reads (written by earlier rows) and writes, its options sections and the
// function that runs it. Dispatch, --from / --to, the resume check, the manifest, the file lookups
// and the --print-config section order all come from it. A new stage is one file in stages/ and
// one row in stage_table.cc.
#include <string>
#include <utility>
#include <vector>

namespace crackscan::pipeline {

struct StageContext;

struct StageDef {
  StageDef() = default;
  /// One row in one expression (the fields below, in this order).
  StageDef(std::string name, std::string folder, std::vector<std::string> inputs, std::vector<std::string> outputs,
           std::vector<std::string> products, std::vector<std::string> options_sections, void (*run)(StageContext&),
           bool reads_recording = false)
      : name(std::move(name)),
        folder(std::move(folder)),
        inputs(std::move(inputs)),
        outputs(std::move(outputs)),
        products(std::move(products)),
        options_sections(std::move(options_sections)),
        reads_recording(reads_recording),
        run(run) {}

  std::string name;    ///< "odometry": --from / --to, manifest, log
  /// "01-odometry": its folder inside --out. Given per row (not counted), so that inserting a row
  /// renames no folder of an existing run.
  std::string folder;
  /// What it reads, "<stage>/<file>" (a file that earlier row lists in `outputs`); --from checks
  /// they exist.
  std::vector<std::string> inputs;
  /// Files and folders it writes into its folder that later stages or the user read; the manifest
  /// records those present after the run. Diagnostics beside them (scans.csv, logs) are not listed.
  std::vector<std::string> outputs;
  /// Final products at the top of --out (cloud.ply, cracks.json, ...), recorded in the manifest.
  std::vector<std::string> products;
  /// Its sections of the pipeline YAML, in --print-config order.
  std::vector<std::string> options_sections;
  bool reads_recording = false;  ///< needs --recording
  void (*run)(StageContext&) = nullptr;
};

/// Every stage in run order.
const std::vector<StageDef>& stageTable();

/// Position of `name` in the table; throws std::invalid_argument listing the stage names.
std::size_t stageIndex(const std::string& name);

/// "<stage>/<file>" -> "<folder>/<file>", relative to --out. Throws std::invalid_argument for an
/// unknown stage or a file that stage does not list in `outputs`.
std::string stageFile(const std::string& ref);

/// The options sections of all rows, in table order (what --print-config lists).
std::vector<std::string> optionSections();

}  // namespace crackscan::pipeline
