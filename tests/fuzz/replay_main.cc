// Drives a fuzz harness without libFuzzer (gcc builds, ctest): every file of the corpus
// directories given, then seeded mutations of each (bit flips, truncations, byte runs, large
// big-endian int32s written over 4-byte words). A crash or a failed check aborts the process and
// fails the test.
//
//   <harness>_replay CORPUS_DIR... [--mutations N] [--seed S]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "tests/fuzz/fuzz_target.h"

namespace {

std::vector<uint8_t> Mutate(const std::vector<uint8_t>& in, std::mt19937_64& rng) {
  std::vector<uint8_t> out = in;
  const auto pick = [&](size_t n) { return n ? static_cast<size_t>(rng() % n) : 0; };
  switch (rng() % 5) {
    case 0:  // flip a few bits
      for (int k = 0; k < 1 + static_cast<int>(rng() % 4) && !out.empty(); ++k)
        out[pick(out.size())] ^= static_cast<uint8_t>(1u << (rng() % 8));
      break;
    case 1:  // cut short
      out.resize(pick(out.size() + 1));
      break;
    case 2:  // a run of one byte value
      if (!out.empty()) {
        const size_t at = pick(out.size());
        const size_t n = std::min(out.size() - at, 1 + pick(16));
        std::memset(out.data() + at, static_cast<int>(rng() & 0xff), n);
      }
      break;
    case 3: {  // a length-like int32 over a 4-byte word: huge, negative, or off by one
      if (out.size() >= 4) {
        const size_t at = pick(out.size() - 3);
        const uint32_t values[] = {0x7fffffffu, 0x80000000u, 0xffffffffu, 0x00010000u, 1u, 0u};
        const uint32_t v = values[rng() % 6];
        for (int b = 0; b < 4; ++b)
          out[at + static_cast<size_t>(b)] = static_cast<uint8_t>(v >> (24 - 8 * b));
      }
      break;
    }
    default:  // trailing bytes
      for (int k = 0; k < 1 + static_cast<int>(rng() % 8); ++k) out.push_back(static_cast<uint8_t>(rng()));
      break;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> dirs;
  long mutations = 200;
  unsigned long long seed = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mutations" && i + 1 < argc)
      mutations = std::strtol(argv[++i], nullptr, 10);
    else if (a == "--seed" && i + 1 < argc)
      seed = std::strtoull(argv[++i], nullptr, 10);
    else
      dirs.push_back(a);
  }
  if (dirs.empty()) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR... [--mutations N] [--seed S]\n", argv[0]);
    return 2;
  }
  std::mt19937_64 rng(seed);
  long inputs = 0;
  for (const auto& dir : dirs) {
    if (!std::filesystem::is_directory(dir)) {
      std::fprintf(stderr, "%s: corpus directory %s does not exist\n", argv[0], dir.c_str());
      return 2;
    }
    std::vector<std::filesystem::path> files;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      if (e.is_regular_file()) files.push_back(e.path());
    std::sort(files.begin(), files.end());  // a fixed order: the mutations repeat with the seed
    for (const auto& f : files) {
      std::ifstream in(f, std::ios::binary);
      const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                       std::istreambuf_iterator<char>());
      LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
      ++inputs;
      for (long m = 0; m < mutations; ++m) {
        const std::vector<uint8_t> x = Mutate(bytes, rng);
        LLVMFuzzerTestOneInput(x.data(), x.size());
        ++inputs;
      }
    }
  }
  std::printf("%s: %ld inputs, no crash\n", argv[0], inputs);
  return 0;
}
