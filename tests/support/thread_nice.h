#pragma once

#include <sys/resource.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace evb::testing_support {

/// The nice values of this process's threads named `name` (/proc/self/task/TID/comm), in the
/// directory's order; a thread that ends while being read is left out.
inline std::vector<int> NiceOfThreads(const std::string& name) {
  std::vector<int> nice;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string got;
    if (!std::getline(comm, got) || got != name) continue;
    errno = 0;
    const int n = getpriority(PRIO_PROCESS, static_cast<id_t>(std::stoi(task.path().filename().string())));
    if (n != -1 || errno == 0) nice.push_back(n);
  }
  return nice;
}

}  // namespace evb::testing_support
