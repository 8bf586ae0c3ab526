#include "server/thread_priority.h"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <iostream>
#include <utility>

#include "server/log_line.h"

namespace evb::server {

void NameThisThread(const std::string& name) {
  // best effort: a name is for people reading top -H; pthread_setname_np fails only on length
  pthread_setname_np(pthread_self(), name.substr(0, 15).c_str());
}

std::string LowerThisThreadPriority(int increment) {
  if (increment <= 0) return "";
  const auto tid = static_cast<id_t>(syscall(SYS_gettid));
  errno = 0;
  const int now = getpriority(PRIO_PROCESS, tid);  // -1 is a valid nice value: errno tells
  if (now == -1 && errno != 0) return std::string("getpriority: ") + std::strerror(errno);
  if (setpriority(PRIO_PROCESS, tid, std::min(19, now + increment)) != 0)
    return std::string("setpriority: ") + std::strerror(errno);
  return "";
}

void LowerThisServerThread(int increment, const char* thread) {
  const std::string error = LowerThisThreadPriority(increment);
  if (!error.empty())
    LogLine(std::cerr) << "reward_server: warning: " << thread << " keeps its priority (" << error << ")";
}

ScoringTbbWorkersObserver::ScoringTbbWorkersObserver(std::string name, int increment)
    : name_(std::move(name)), increment_(increment) {
  observe(true);
}

ScoringTbbWorkersObserver::~ScoringTbbWorkersObserver() { observe(false); }

void ScoringTbbWorkersObserver::on_scheduler_entry(bool is_worker) {
  // a TBB worker serves every arena; seen once, it keeps its name and its lowered priority
  // (raising it back would need CAP_SYS_NICE), which is what the server wants of every thread
  // that scores
  thread_local bool seen = false;
  if (!is_worker || seen) return;
  seen = true;
  NameThisThread(name_);
  LowerThisServerThread(increment_, "a TBB worker that scores");
}

}  // namespace evb::server
