#pragma once

#include <sys/types.h>

#include <chrono>
#include <string>
#include <vector>

namespace evb::workers {

/// A rollout_worker (or any) child process, its stdout and stderr appended to a log file. The
/// child gets SIGTERM when the parent dies (PR_SET_PDEATHSIG), so a learner killed outright leaves
/// no workers or servers behind. Stop() (also run by the destructor) sends SIGTERM, waits up to
/// the grace period, then SIGKILLs and reaps it.
class WorkerProcess {
 public:
  /// Starts argv[0] (a path) with argv; throws InputError naming the program when it cannot.
  WorkerProcess(const std::vector<std::string>& argv, const std::string& log_path);
  ~WorkerProcess();
  WorkerProcess(const WorkerProcess&) = delete;
  WorkerProcess& operator=(const WorkerProcess&) = delete;

  /// Whether it is still running (reaps it when it has exited).
  bool Running();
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

}  // namespace evb::workers
