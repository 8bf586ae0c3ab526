#pragma once

#include <string>

#include <tbb/task_scheduler_observer.h>

namespace evb::server {

/// Scheduling priority of the server's threads (docs/server.md "Threads and priorities").
/// Linux keeps a nice value per thread, so the threads that score batches can yield to the ones
/// that receive requests and publish replies, and to whatever else runs on the host, without the
/// process's other threads giving anything up. Raising one's own nice value needs no privilege.

/// Names the calling thread (at most 15 characters; Linux's limit), for top -H and /proc.
void NameThisThread(const std::string& name);

/// Adds `increment` (> 0) to the calling thread's nice value, up to 19. Returns "" or why it
/// could not (setpriority's error).
std::string LowerThisThreadPriority(int increment);
/// The same for a server thread: a failure is a warning on stderr naming `thread`, not an error
/// (the thread then scores at the server's priority).
void LowerThisServerThread(int increment, const char* thread);

/// While it exists, every TBB worker thread that joins the arena of the thread that made it is
/// named `name` and lowered by `increment` (0: not lowered), once per thread: a TBB worker keeps
/// its name and lowered priority afterwards. Made by each batch worker for its own implicit
/// arena: the TBB workers that help its Score calls are the rest of the scoring threads. (A new
/// thread inherits its creator's name, so without it TBB's workers would bear the name of the
/// batch worker that first needed them.)
class ScoringTbbWorkersObserver : public tbb::task_scheduler_observer {
 public:
  ScoringTbbWorkersObserver(std::string name, int increment);
  ~ScoringTbbWorkersObserver() override;
  void on_scheduler_entry(bool is_worker) override;

 private:
  std::string name_;
  int increment_;
};

}  // namespace evb::server
