#pragma once

#include <stdlib.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <gtest/gtest.h>

namespace evb::testing_support {

/// A directory of a test's own under the test temporary directory (::testing::TempDir()), made
/// fresh (mkdtemp: PREFIX followed by six random characters) and removed with everything in it
/// when destroyed, so a test run leaves nothing behind. Declare it before whatever writes into it
/// (a child process, an open file), so that it goes last.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& prefix) {
    std::string pattern = ::testing::TempDir() + prefix + "XXXXXX";
    std::vector<char> buf(pattern.begin(), pattern.end());
    buf.push_back('\0');
    if (::mkdtemp(buf.data()) == nullptr) throw std::runtime_error("ScratchDir: mkdtemp failed for " + pattern);
    path_ = std::string(buf.data()) + "/";
  }
  ~ScratchDir() {
    std::error_code ignored;  // (a destructor does not throw; a leftover is only untidy)
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  /// The directory, ending in '/'.
  const std::string& path() const { return path_; }
  /// path() + name.
  std::string File(const std::string& name) const { return path_ + name; }

 private:
  std::string path_;
};

}  // namespace evb::testing_support
