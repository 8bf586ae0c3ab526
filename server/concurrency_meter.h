#pragma once

#include <algorithm>
#include <chrono>

namespace evb::server {

/// How many calls ran at once, on average, while one call ran: the time integral of the running
/// count between its Begin and its End, over its duration. The batcher measures a model's rate
/// (rows per microsecond, which sizes its slices: BatchingConfig::max_batch_ms) as a Score call's
/// rows over its time times this, the rate of the whole machine: two calls sharing the cores
/// each take about twice as long. Taken at face value, that halved rate cut a lone client's
/// 4096-row requests into slices which the two batch workers then scored side by side, each
/// again at about half the rate, so the server stayed there: with a Python caller of 4096-row
/// requests on a fresh server (bench/fresh_server.py, client and server of 4d84530) 1.5-2.0 Score
/// calls a request and a median call of 4.9 ms, against 1.02 and 2.28 ms with this server
/// (docs/protocol.md "Client memory" has all four combinations of the two changes).
///
/// Not thread-safe: the owner serialises calls (the batcher's mutex).
class ConcurrencyMeter {
 public:
  using Clock = std::chrono::steady_clock;
  /// What End needs of a call's start.
  struct Token {
    double integral_us = 0;
    Clock::time_point start;
  };

  Token Begin(Clock::time_point now) {
    Advance(now);
    ++running_;
    return Token{integral_us_, now};
  }
  /// The mean number of calls running during the call begun with token (itself included, >= 1).
  double End(const Token& token, Clock::time_point now) {
    Advance(now);
    --running_;
    const double us = std::chrono::duration<double, std::micro>(now - token.start).count();
    if (us <= 0) return 1.0;
    return std::max(1.0, (integral_us_ - token.integral_us) / us);
  }
  int running() const { return running_; }

 private:
  void Advance(Clock::time_point now) {
    if (now > since_) {
      integral_us_ += running_ * std::chrono::duration<double, std::micro>(now - since_).count();
      since_ = now;
    }
  }
  int running_ = 0;
  double integral_us_ = 0;  // running count x time, in call-microseconds
  Clock::time_point since_{};
};

}  // namespace evb::server
