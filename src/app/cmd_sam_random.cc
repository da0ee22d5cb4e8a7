// `crackscan sam make-random`: a random-weight checkpoint in the official key layout (tests, timing).
#include <chrono>
#include <cstdio>
#include <memory>

#include "app/commands.h"
#include "sam/checkpoint.h"
#include "sam/model.h"

namespace crackscan::app {

void addSamMakeRandomCommand(CLI::App& sam) {
  struct SamRandomArgs {
    std::string model = "vit_b", out;
    uint64_t seed = 0;
  };
  auto r = std::make_shared<SamRandomArgs>();
  auto* mr = sam.add_subcommand("make-random", "Write a random-weight checkpoint in the official key layout");
  mr->add_option("--model", r->model, "vit_b | vit_l | vit_h | vit_t")
      ->check(CLI::IsMember({"vit_b", "vit_l", "vit_h", "vit_t"}))->capture_default_str();
  mr->add_option("--out", r->out, "output .pth file")->required();
  mr->add_option("--seed", r->seed, "random seed")->capture_default_str();
  mr->callback([r] {
    const auto t0 = std::chrono::steady_clock::now();
    sam::Sam net = sam::randomSam(sam::samConfigFor(r->model), r->seed);
    const sam::StateDict sd = sam::samStateDict(*net);
    sam::writeStateDict(r->out, sd);
    std::printf("%s: random %s checkpoint, %zu tensors, %lld parameters, seed %llu (%.1f s)\n", r->out.c_str(),
                r->model.c_str(), sd.size(), static_cast<long long>(sam::parameterCount(*net)),
                static_cast<unsigned long long>(r->seed),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  });
}

}  // namespace crackscan::app
