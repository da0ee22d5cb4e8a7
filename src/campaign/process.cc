#include "campaign/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>

namespace crackscan::campaign {
namespace {

namespace fs = std::filesystem;

volatile sig_atomic_t g_child = 0;        // pid of the running child, 0 when none
volatile sig_atomic_t g_interrupted = 0;  // last signal passed on

void forward(int sig) {
  g_interrupted = sig;
  // To the child's whole process group, as a terminal would: snakemake and its local jobs alike.
  if (g_child > 0) kill(-static_cast<pid_t>(g_child), sig);
}

struct Forwarding {
  struct sigaction old_int {}, old_term {}, old_hup {};
  Forwarding() {
    struct sigaction sa {};
    sa.sa_handler = forward;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int);
    sigaction(SIGTERM, &sa, &old_term);
    sigaction(SIGHUP, &sa, &old_hup);
  }
  ~Forwarding() {
    sigaction(SIGINT, &old_int, nullptr);
    sigaction(SIGTERM, &old_term, nullptr);
    sigaction(SIGHUP, &old_hup, nullptr);
  }
};

}  // namespace

std::string findExecutable(const std::string& exe) {
  if (exe.find('/') != std::string::npos) return exe;
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t colon = std::min(p.find(':', start), p.size());
    const fs::path cand = fs::path(p.substr(start, colon - start)) / exe;
    if (access(cand.c_str(), X_OK) == 0) return cand.string();
    start = colon + 1;
  }
  return "";
}

std::string shellJoin(const std::vector<std::string>& args) {
  std::string s;
  for (const auto& a : args) {
    std::string q = a;
    if (a.empty() || a.find_first_of(" \t\n'\"\\$`*?[]{}()<>|&;#~!") != std::string::npos) {
      q = "'";
      for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
      q += "'";
    }
    s += (s.empty() ? "" : " ") + q;
  }
  return s;
}

ChildOutcome runChild(const ChildSpec& spec) {
  ChildOutcome r;
  const std::string exe = findExecutable(spec.exe);
  if (exe.empty()) {
    r.what = "cannot start " + spec.exe + ": not found in PATH";
    return r;
  }
  // Everything the child needs is prepared before fork: after it only async-signal-safe calls.
  std::vector<std::string> argv_s = {exe};
  argv_s.insert(argv_s.end(), spec.args.begin(), spec.args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  int err_pipe[2];
  if (pipe2(err_pipe, O_CLOEXEC) != 0) {
    r.what = std::string("pipe: ") + std::strerror(errno);
    return r;
  }
  Forwarding forwarding;
  g_interrupted = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    r.what = std::string("fork: ") + std::strerror(errno);
    close(err_pipe[0]);
    close(err_pipe[1]);
    return r;
  }
  if (pid == 0) {
    // Its own process group: a Ctrl-C on the terminal reaches this process only, which passes it
    // on once (the child would otherwise get it twice).
    setpgid(0, 0);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    signal(SIGHUP, SIG_DFL);
    int code = 0;
    if (!spec.cwd.empty() && chdir(spec.cwd.c_str()) != 0) code = errno;
    const int in = open("/dev/null", O_RDONLY);
    if (in >= 0) dup2(in, STDIN_FILENO);
    if (!code && !spec.log.empty()) {
      const int out = open(spec.log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (out < 0) code = errno;
      else dup2(out, STDOUT_FILENO), dup2(out, STDERR_FILENO);
    }
    if (!code) execv(exe.c_str(), argv.data());
    if (!code) code = errno;
    (void)!write(err_pipe[1], &code, sizeof code);
    _exit(127);
  }
  setpgid(pid, pid);  // also here, so that a signal right after fork finds the group
  g_child = pid;
  close(err_pipe[1]);
  int child_errno = 0;
  const bool exec_failed = read(err_pipe[0], &child_errno, sizeof child_errno) == sizeof child_errno;
  close(err_pipe[0]);
  int status = 0;
  struct rusage ru {};
  while (wait4(pid, &status, 0, &ru) < 0) {
    if (errno != EINTR) {
      g_child = 0;
      r.what = std::string("wait4: ") + std::strerror(errno);
      return r;
    }
  }
  g_child = 0;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.cpu_s = ru.ru_utime.tv_sec + 1e-6 * ru.ru_utime.tv_usec + ru.ru_stime.tv_sec + 1e-6 * ru.ru_stime.tv_usec;
  r.max_rss_mb = ru.ru_maxrss / 1024.0;  // Linux: kB
  r.interrupted_by = g_interrupted;
  if (exec_failed) {
    r.what = "cannot start " + exe + ": " + std::strerror(child_errno);
    return r;
  }
  r.started = true;
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
    r.ok = r.exit_code == 0;
    r.what = "exit status " + std::to_string(r.exit_code);
  } else if (WIFSIGNALED(status)) {
    r.signal = WTERMSIG(status);
    r.what = "killed by signal " + std::to_string(r.signal) + " (" + strsignal(r.signal) + ")";
  } else {
    r.what = "ended with status " + std::to_string(status);
  }
  return r;
}

}  // namespace crackscan::campaign
