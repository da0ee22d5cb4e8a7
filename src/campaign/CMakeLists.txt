# campaign: `crackscan campaign` (docs/campaign.md): members of a campaign (CSV or folder), the
# config and command line of the Snakemake workflow (workflow/Snakefile), the member jobs, and the
# campaign index (index.json/html). Snakemake schedules; nothing here does.
crackscan_add_library(crackscan_campaign
  SOURCES members.cc campaign.cc process.cc member_job.cc index.cc run.cc
  DEPS crackscan_core crackscan_pipeline crackscan_bench_scenes yaml-cpp fmt::fmt nlohmann_json::nlohmann_json)
# The workflow folder of this source tree, the default when CRACKSCAN_WORKFLOW_DIR is not set.
target_compile_definitions(crackscan_campaign PRIVATE CRACKSCAN_WORKFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}/workflow")
crackscan_add_test(campaign_test SOURCES campaign_test.cc index_test.cc DEPS crackscan_campaign)
# The workflow end to end with a stand-in `crackscan run` (seconds): local, and through a local
# single-node Slurm (scripts/slurm-local.sh). Both skip (77) without snakemake / Slurm. Label
# campaign (and slurm): `ctest -L campaign` runs them, `-LE slurm` leaves the Slurm one out.
if(CRACKSCAN_BUILD_TESTS)
  add_test(NAME campaign_workflow
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflow_test.sh $<TARGET_FILE:crackscan> ${PROJECT_SOURCE_DIR} local)
  add_test(NAME campaign_workflow_slurm
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/workflow_test.sh $<TARGET_FILE:crackscan> ${PROJECT_SOURCE_DIR} slurm)
  set_tests_properties(campaign_workflow PROPERTIES LABELS campaign SKIP_RETURN_CODE 77 TIMEOUT 180)
  # One Slurm cluster at a time: its ports are fixed.
  set_tests_properties(campaign_workflow_slurm PROPERTIES LABELS "campaign;slurm" SKIP_RETURN_CODE 77 TIMEOUT 300
    RESOURCE_LOCK crackscan_slurm_local)
endif()
