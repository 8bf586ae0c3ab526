#include <cstdint>
struct sched_attr { uint32_t size, sched_policy; uint64_t sched_flags; int32_t sched_nice; uint32_t sched_priority; uint64_t sched_runtime, sched_deadline, sched_period; uint32_t sched_util_min, sched_util_max; };
#include <sys/syscall.h>
#include <unistd.h>
#include <cstdlib>
#include <cstring>
inline void ExperimentSlice(const char* var) {
  const char* v = std::getenv(var);
  if (!v || !*v) return;
  sched_attr a;
  std::memset(&a, 0, sizeof a);
  if (syscall(SYS_sched_getattr, 0, &a, sizeof a, 0) != 0) return;
  a.size = sizeof a;
  a.sched_runtime = static_cast<unsigned long long>(std::atof(v) * 1000);
  syscall(SYS_sched_setattr, 0, &a, 0);
}
