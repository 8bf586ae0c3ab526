// server/log_line.h: a log line reaches its stream in one write, newline included, so lines the
// server's threads write at the same time cannot cut into each other.
#include "server/log_line.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <mutex>
#include <streambuf>
#include <string>
#include <thread>
#include <vector>

namespace evb::server {
namespace {

// a stream buffer that keeps each write it is handed apart, and is safe to share between threads
// (as stderr is, under stdio's lock)
class WritesKeptApart : public std::streambuf {
 public:
  std::vector<std::string> writes() {
    std::lock_guard<std::mutex> lock(mu_);
    return writes_;
  }

 protected:
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    std::lock_guard<std::mutex> lock(mu_);
    writes_.emplace_back(s, static_cast<size_t>(n));
    return n;
  }
  int_type overflow(int_type c) override {
    if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
    const char ch = traits_type::to_char_type(c);
    return xsputn(&ch, 1) == 1 ? c : traits_type::eof();
  }

 private:
  std::mutex mu_;
  std::vector<std::string> writes_;
};

TEST(LogLineTest, ALineOfManyPartsIsOneWriteEndingInANewline) {
  WritesKeptApart buf;
  std::ostream out(&buf);
  LogLine(out) << "reward_server: event=metrics url=http://"
               << "127.0.0.1" << ':' << 44025 << "/metrics";
  const auto writes = buf.writes();
  ASSERT_EQ(writes.size(), 1u);
  EXPECT_EQ(writes[0], "reward_server: event=metrics url=http://127.0.0.1:44025/metrics\n");
}

TEST(LogLineTest, LinesOfThreadsLoggingAtOnceStayWhole) {
  WritesKeptApart buf;
  std::ostream out(&buf);
  constexpr int kThreads = 4, kLines = 200;
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&out, t] {
      for (int i = 0; i < kLines; ++i) LogLine(out) << "thread=" << t << " line=" << i << " end";
    });
  for (auto& th : threads) th.join();
  const auto writes = buf.writes();
  ASSERT_EQ(writes.size(), static_cast<size_t>(kThreads * kLines));
  std::vector<int> next(kThreads, 0);  // each thread's lines arrive whole and in its order
  for (const std::string& w : writes) {
    int t = -1, i = -1;
    ASSERT_EQ(std::sscanf(w.c_str(), "thread=%d line=%d end\n", &t, &i), 2) << w;
    ASSERT_GE(t, 0);
    ASSERT_LT(t, kThreads);
    EXPECT_EQ(i, next[t]++) << w;
    EXPECT_EQ(w, "thread=" + std::to_string(t) + " line=" + std::to_string(i) + " end\n");
  }
}

}  // namespace
}  // namespace evb::server
