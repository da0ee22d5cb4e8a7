#pragma once
// Child processes of the campaign: snakemake (from `crackscan campaign`) and `crackscan run` /
// `crackscan compare` (from the member jobs). SIGINT, SIGTERM and SIGHUP received while the child
// runs are passed on to it, so that stopping the campaign stops the work under it instead of
// leaving orphans that keep writing into a member's folder.
#include <string>
#include <vector>

namespace crackscan::campaign {

struct ChildOutcome {
  bool started = false;
  bool ok = false;                 ///< exited with status 0
  int exit_code = -1;              ///< exit status, or -1 when killed by a signal
  int signal = 0;                  ///< the signal that ended it, 0 if none
  int interrupted_by = 0;          ///< a signal this process received and passed on (0: none)
  std::string what;                ///< "exit status 1", "killed by signal 9 (Killed)", "cannot start ..."
  double wall_s = 0;               ///< [s]
  double cpu_s = 0;                ///< [s] user + system time of the child and its waited-for children
  double max_rss_mb = 0;           ///< [MiB] peak resident memory of the largest process
};

struct ChildSpec {
  std::string exe;                 ///< absolute path (no PATH search) or a name looked up in PATH
  std::vector<std::string> args;   ///< argv without the program
  std::string cwd;                 ///< working folder ("" = this one)
  std::string log;                 ///< append stdout + stderr here ("" = inherit), stdin from /dev/null
};

/// Runs the child, waits for it. Never throws for the child's failure: it is in the outcome.
ChildOutcome runChild(const ChildSpec& spec);

/// `exe` if it is a path, else its location in PATH ("" when not found).
std::string findExecutable(const std::string& exe);

/// The arguments shell-quoted where needed, joined by spaces (for logs).
std::string shellJoin(const std::vector<std::string>& args);

}  // namespace crackscan::campaign
