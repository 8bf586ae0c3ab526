// Linked into every program of a ThreadSanitizer build (EVB_SANITIZE=thread; CMakeLists.txt), never
// into a normal build. Debian's oneTBB is not built with TSan, so the happens-before edges of its
// task scheduler (a parallel_for's join) are invisible to TSan, which then reports every block a
// TBB worker wrote and the caller read after the join as a race. With TBB capped at one thread,
// parallel_for runs on its caller, and TSan checks what it can see: the project's own threads (the
// server's dispatch and batch workers, the client's pump, the rollout workers).
#include <tbb/global_control.h>

namespace {
const tbb::global_control serial_tbb(tbb::global_control::max_allowed_parallelism, 1);
}  // namespace
