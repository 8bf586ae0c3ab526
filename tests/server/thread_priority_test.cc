// The server's thread priorities: a thread lowers only itself and stops at nice 19; the observer
// names and lowers the TBB workers that join its maker's arena, and not the maker.
#include "server/thread_priority.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <fstream>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace evb::server {
namespace {

int NiceOf(id_t tid) {
  errno = 0;
  const int n = getpriority(PRIO_PROCESS, tid);
  EXPECT_EQ(errno, 0);
  return n;
}
id_t ThisTid() { return static_cast<id_t>(syscall(SYS_gettid)); }

TEST(ThreadPriorityTest, AThreadLowersOnlyItselfAndStopsAt19) {
  const int base = NiceOf(0);
  if (base > 16) GTEST_SKIP() << "the test runs at nice " << base;
  int after_first = 0, after_second = 0;
  std::string first_error, second_error;
  std::thread t([&] {
    first_error = LowerThisThreadPriority(3);
    after_first = NiceOf(ThisTid());
    second_error = LowerThisThreadPriority(100);
    after_second = NiceOf(ThisTid());
  });
  t.join();
  EXPECT_EQ(first_error, "");
  EXPECT_EQ(second_error, "");
  EXPECT_EQ(after_first, base + 3);
  EXPECT_EQ(after_second, 19);
  EXPECT_EQ(NiceOf(0), base) << "the main thread was lowered too";
  EXPECT_EQ(LowerThisThreadPriority(0), "");  // 0: nothing to do
  EXPECT_EQ(NiceOf(0), base);
}

TEST(ThreadPriorityTest, TheObserverLowersTheTbbWorkersOfItsArenaNotItsMaker) {
  const int base = NiceOf(0);
  if (base > 14) GTEST_SKIP() << "the test runs at nice " << base;
  if (tbb::this_task_arena::max_concurrency() < 2) GTEST_SKIP() << "TBB has no worker thread here";
  std::mutex mutex;
  // each thread other than the maker that ran an iteration, with its nice value and name as it
  // saw them then (a TBB worker may end before the test could look it up afterwards)
  std::map<id_t, std::pair<int, std::string>> helpers;
  int maker_nice = 0;
  std::thread maker([&] {
    const ScoringTbbWorkersObserver observer("evb-test-score", 5);
    const id_t me = ThisTid();
    // iterations that wait for each other until a second thread (a TBB worker) has run one
    std::atomic<bool> helped{false};
    tbb::parallel_for(0, 64, 1, [&](int) {
      if (ThisTid() != me) {
        std::ifstream comm("/proc/thread-self/comm");
        std::string name;
        std::getline(comm, name);
        const int nice = NiceOf(ThisTid());
        std::lock_guard<std::mutex> lock(mutex);
        helpers[ThisTid()] = {nice, name};
        helped = true;
      }
      for (int spin = 0; spin < 200 && !helped; ++spin) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    });
    maker_nice = NiceOf(me);
  });
  maker.join();
  EXPECT_EQ(maker_nice, base) << "the observer's maker was lowered";
  ASSERT_FALSE(helpers.empty()) << "no TBB worker joined in 1 s";
  for (const auto& [tid, seen] : helpers) {
    EXPECT_EQ(seen.first, base + 5) << "TBB worker " << tid;
    EXPECT_EQ(seen.second, "evb-test-score") << "TBB worker " << tid;
  }
}

}  // namespace
}  // namespace evb::server
