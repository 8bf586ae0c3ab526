// One line of the server's log, composed in memory and handed to its stream in a single write
// when the LogLine goes out of scope. The server's threads log at the same time (the receive
// thread's decode errors, the main thread's start and metrics lines): written operand by operand,
// one thread's line could be cut in two by another's, and a reader of the log (a person, a test
// looking for "event=metrics url=...") would find neither whole.
#pragma once

#include <ostream>
#include <sstream>
#include <string>

namespace evb::server {

class LogLine {
 public:
  explicit LogLine(std::ostream& to) : to_(to) {}
  LogLine(const LogLine&) = delete;
  LogLine& operator=(const LogLine&) = delete;
  ~LogLine() {
    line_ << '\n';
    const std::string text = line_.str();
    to_.write(text.data(), static_cast<std::streamsize>(text.size()));
    to_.flush();
  }

  template <class T>
  LogLine& operator<<(const T& value) {
    line_ << value;
    return *this;
  }

 private:
  std::ostream& to_;
  std::ostringstream line_;
};

}  // namespace evb::server
