#pragma once

#include <cstddef>
#include <cstdint>

/// The libFuzzer entry point each harness defines. Built with clang and -fsanitize=fuzzer
/// (EVB_FUZZ=ON, scripts/fuzz.sh) it is driven by libFuzzer; otherwise tests/fuzz/replay_main.cc
/// drives it over the committed corpus and seeded mutations of it (a ctest case).
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
