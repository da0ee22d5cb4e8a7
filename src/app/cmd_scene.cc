// `crackscan scene random`: write a random inspection scene (sim/random_scene.h) as YAML.
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "sim/random_scene.h"
#include "sim/scene_spec.h"
#include "sim/scene_writer.h"

namespace crackscan::app {

void addSceneCommand(CLI::App& app) {
  // `crackscan scene random`: the scene file alone (to inspect, edit or commit).
  auto* scene_cmd = app.add_subcommand("scene", "Scene files: write a random inspection scene");
  scene_cmd->require_subcommand(1);
  auto* rnd = scene_cmd->add_subcommand("random", "Write random inspection scene SEED as YAML (docs/scene-format.md)");
  struct RandomArgs {
    std::uint64_t seed = 0;
    std::string member, out;
    bool full = false;
  };
  auto r = std::make_shared<RandomArgs>();
  rnd->add_option("--seed", r->seed, "scene seed (0-999 training/tuning, 1000+ evaluation only)")->required();
  std::string members;
  for (auto t : sim::allMemberTypes()) members += (members.empty() ? "" : ", ") + sim::toString(t);
  rnd->add_option("--member", r->member, "member type (" + members + "); default: drawn from the seed (seed % 6)");
  rnd->add_flag("--full", r->full, "full recording settings (5 Hz, full resolution, longer path), not reduced");
  rnd->add_option("--out", r->out, "scene YAML to write")->required();
  rnd->callback([r] {
    sim::RandomSceneOptions ro;
    ro.reduced = !r->full;
    if (!r->member.empty()) {
      try {
        ro.member = sim::parseMemberType(r->member);
      } catch (const std::invalid_argument& e) {
        throw CLI::ValidationError("--member", e.what());
      }
    }
    const sim::SceneSpec spec = sim::randomScene(r->seed, ro);
    sim::saveSceneSpec(spec, r->out);
    std::cout << "wrote " << r->out << " (" << spec.name << ": " << spec.primitives.size() << " primitives, "
              << spec.cracks.size() << " cracks, " << spec.distractors.size() << " look-alikes, "
              << spec.trajectory.duration_s << " s"
              << (sim::isEvaluationSeed(r->seed) ? "; evaluation seed: do not tune on it" : "") << ")\n";
  });
}

}  // namespace crackscan::app
