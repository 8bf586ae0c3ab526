#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace evb {

/// A child process (a rollout_worker, a reward_server, a load client), its stdout and stderr appended to a
/// log file. The child gets SIGTERM when the parent dies (PR_SET_PDEATHSIG), so a learner killed outright
/// leaves no workers or servers behind. Stop() (also run by the destructor) sends SIGTERM, waits up to the
/// grace period, then SIGKILLs and reaps it.
class ChildProcess {
 public:
  /// Starts argv[0] (a path) with argv; throws InputError naming the program when it cannot.
  ChildProcess(const std::vector<std::string>& argv, const std::string& log_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  /// Whether it is still running (reaps it when it has exited).
  bool Running();
  /// Waits for it to exit on its own and returns its exit code (as Stop's).
  int Wait();
  /// Terminates it (SIGTERM, then SIGKILL after grace) and returns its exit code (128 + signal when
  /// killed by one); the first result again on later calls.
  int Stop(std::chrono::milliseconds grace = std::chrono::milliseconds(5000));
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  bool reaped_ = false;
  int exit_code_ = -1;
};

/// The path of a program next to the running executable (/proc/self/exe's directory + name).
std::string SiblingProgram(const std::string& name);

}  // namespace evb
