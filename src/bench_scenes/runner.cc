#include "bench_scenes/runner.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "core/atomic_file.h"
#include "sim/scene_spec.h"

extern char** environ;

namespace crackscan::bench {
namespace {

namespace fs = std::filesystem;

std::string readText(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string shellJoin(const std::vector<std::string>& args) {
  std::string s;
  for (const auto& a : args) s += (s.empty() ? "" : " ") + a;
  return s;
}

struct ChildStatus {
  bool ok = false;
  std::string what;  ///< "exit status 1", "killed by signal 11 (Segmentation fault)"
};

// Runs exe + args with stdout and stderr appended to `log`, stdin from /dev/null; waits for it.
ChildStatus runChild(const std::string& exe, const std::vector<std::string>& args, const fs::path& log) {
  {
    std::ofstream l(log, std::ios::app);
    l << "\n$ " << exe << " " << shellJoin(args) << "\n";
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  std::vector<std::string> argv_s = {exe};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return {false, "cannot start " + exe + ": " + std::strerror(rc)};
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return {false, std::string("waitpid: ") + std::strerror(errno)};
  if (WIFEXITED(status)) return {WEXITSTATUS(status) == 0, "exit status " + std::to_string(WEXITSTATUS(status))};
  if (WIFSIGNALED(status))
    return {false, "killed by signal " + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")"};
  return {false, "ended with status " + std::to_string(status)};
}

bool hasStep(const BenchOptions& o, const std::string& s) {
  return std::find(o.steps.begin(), o.steps.end(), s) != o.steps.end();
}

SceneResult runScene(const BenchScene& scene, const BenchOptions& o, const std::string& config) {
  SceneResult r;
  r.scene = scene;
  const fs::path dir = fs::path(o.out_dir) / "scenes" / scene.id;
  const fs::path sim = dir / "sim", run = dir / "run", log = dir / "log.txt", key_file = dir / "scene.key";
  auto fail = [&](const std::string& stage, const std::string& reason) {
    r.ok = false;
    r.failed_stage = stage;
    r.reason = reason;
    return r;
  };
  try {
    ensureDirectory(dir.string());
    if (hasStep(o, "simulate") || hasStep(o, "run")) std::ofstream truncate(log, std::ios::trunc);  // a fresh log per attempt
    // 1. Simulation, cached: the same scene (key) with a finished summary.json is not redone.
    if (hasStep(o, "simulate")) {
      std::string key = sceneKey(scene, o);
      // The scene YAML the simulation must have been made from: a preset's or file's text (in the
      // key), or the generator's output for a random seed, so a changed generator resimulates.
      std::string yaml;
      if (scene.source == SceneSource::kRandom) {
        const fs::path y = dir / "scene.yaml";
        std::vector<std::string> args = {"--log-level", "warn", "scene", "random", "--seed", std::to_string(scene.seed)};
        if (o.full) args.push_back("--full");
        args.insert(args.end(), {"--out", y.string()});
        if (runChild(o.exe, args, log).ok) yaml = readText(y);
        key += yaml;
      } else if (scene.source == SceneSource::kFile) {
        yaml = readText(scene.file);
      }
      const bool cached = !o.resimulate && fs::exists(sim / "summary.json") && fs::exists(key_file) &&
                          readText(key_file) == key && (yaml.empty() || readText(sim / "scene.yaml") == yaml);
      if (cached) {
        std::ofstream(log, std::ios::app) << "simulation cached: " << sim.string() << "\n";
      } else {
        std::error_code ec;
        fs::remove(key_file, ec);
        fs::remove_all(sim, ec);
        const auto t0 = std::chrono::steady_clock::now();
        const ChildStatus st = runChild(o.exe, simulateArgs(scene, sim.string(), o), log);
        if (!st.ok) {
          const std::string why = lastErrorLine(readText(log));
          return fail("simulate", why.empty() ? st.what : why + " (" + st.what + ")");
        }
        writeFileAtomically(key_file.string(), key);
        r.stage_seconds.emplace_back(
            "simulate", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
    }
    if (!fs::exists(sim / "summary.json")) return fail("simulate", "no simulation in " + sim.string());
    // 2. The pipeline with the ground truth.
    if (hasStep(o, "run")) {
      const ChildStatus st = runChild(o.exe, runArgs(sim.string(), run.string(), config, o), log);
      if (!st.ok) {
        const auto [stage, why] = failureFromRun(run.string(), readText(log));
        return fail(stage, why.empty() ? st.what : why + " (" + st.what + ")");
      }
    }
    // 3. Figures.
    if (hasStep(o, "collect")) {
      if (!fs::exists(run / "08-report" / "eval.json")) {
        const auto [stage, why] = failureFromRun(run.string(), readText(log));
        return fail(stage, why.empty() ? "no " + (run / "08-report/eval.json").string() : why);
      }
      collectFigures(sim.string(), run.string(), r);
    }
    r.ok = true;
  } catch (const std::exception& e) {
    return fail("collect", e.what());
  }
  return r;
}

}  // namespace

void BenchOptions::check() const {
  if (out_dir.empty()) throw std::invalid_argument("BenchOptions.out_dir is empty");
  if (exe.empty()) throw std::invalid_argument("BenchOptions.exe is empty");
  if (jobs < 1) throw std::invalid_argument("BenchOptions.jobs must be >= 1, got " + std::to_string(jobs));
  if (steps.empty()) throw std::invalid_argument("BenchOptions.steps is empty");
  for (const auto& s : steps)
    if (s != "simulate" && s != "run" && s != "collect")
      throw std::invalid_argument("BenchOptions.steps: '" + s + "' is not simulate, run or collect");
}

std::vector<std::string> simulateArgs(const BenchScene& scene, const std::string& sim_dir, const BenchOptions& o) {
  std::vector<std::string> a = {"--log-level", o.log_level, "simulate"};
  switch (scene.source) {
    case SceneSource::kRandom:
      a.insert(a.end(), {"--random", std::to_string(scene.seed)});
      if (o.full) a.push_back("--full");
      break;
    case SceneSource::kPreset: a.insert(a.end(), {"--preset", scene.preset, "--seed", std::to_string(scene.seed)}); break;
    case SceneSource::kFile: a.insert(a.end(), {"--scene", scene.file, "--seed", std::to_string(scene.seed)}); break;
  }
  a.insert(a.end(), {"--out", sim_dir});
  return a;
}

std::vector<std::string> runArgs(const std::string& sim_dir, const std::string& run_dir, const std::string& config,
                                 const BenchOptions& o) {
  const fs::path s(sim_dir);
  std::vector<std::string> a = {"--log-level", o.log_level, "run", "--recording", (s / "recording.bag").string(),
                                "--calib", (s / "calibration.yaml").string(), "--gt", sim_dir, "--out", run_dir};
  if (!config.empty()) a.insert(a.end(), {"--config", config});
  return a;
}

std::string sceneKey(const BenchScene& scene, const BenchOptions& o) {
  std::vector<std::string> args = simulateArgs(scene, "", o);
  args.erase(args.begin(), args.begin() + 2);  // the log level does not change the scene
  std::string key = shellJoin(args) + "\n";
  std::string yaml_path;
  if (scene.source == SceneSource::kFile) yaml_path = scene.file;
  if (scene.source == SceneSource::kPreset) yaml_path = (fs::path(sim::configDir()) / "scenes" / (scene.preset + ".yaml")).string();
  if (!yaml_path.empty()) {
    std::ifstream in(yaml_path, std::ios::binary);
    if (!in) throw std::runtime_error(yaml_path + ": cannot read the scene");
    key += readText(yaml_path);
  }
  return key;
}

BenchRun runBench(const std::vector<BenchScene>& scenes, const BenchOptions& o, const SceneDoneFn& on_done) {
  o.check();
  ensureDirectory(o.out_dir);
  const std::string config = o.config.empty() ? std::string() : fs::absolute(o.config).string();
  std::vector<SceneResult> results(scenes.size());
  std::atomic<std::size_t> next{0};
  std::size_t done = 0;
  std::mutex m;
  auto worker = [&] {
    for (std::size_t i; (i = next++) < scenes.size();) {
      SceneResult r = runScene(scenes[i], o, config);
      std::lock_guard<std::mutex> lock(m);
      results[i] = std::move(r);
      ++done;
      if (on_done) on_done(results[i], done, scenes.size());
    }
  };
  std::vector<std::thread> threads;
  const int n = std::min<int>(o.jobs, static_cast<int>(std::max<std::size_t>(scenes.size(), 1)));
  for (int k = 0; k < n; ++k) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  BenchRun out;
  out.aggregates = aggregateBench(results);
  nlohmann::json opts = {{"out", o.out_dir}, {"exe", o.exe}, {"jobs", o.jobs}, {"mode", o.full ? "full" : "reduced"},
                         {"steps", o.steps}, {"config", config}};
  out.outputs = writeBenchOutputs(o.out_dir, results, out.aggregates, opts);
  out.scenes = std::move(results);
  return out;
}

}  // namespace crackscan::bench
