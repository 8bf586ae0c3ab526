#include "core/io/npy.h"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "core/base/check.h"
#include "tests/support/scratch_dir.h"

namespace evb {
namespace {

class NpyTest : public ::testing::Test {
 protected:
  testing_support::ScratchDir scratch_{"npy_test_"};
  std::string Path(const std::string& name) { return scratch_.File(name); }
  // a hand-built .npy with the given header dict and payload
  std::string Write(const std::string& name, const std::string& dict, const std::string& payload, int major = 1) {
    std::string header = dict;
    const size_t prefix = major == 1 ? 10 : 12;
    header.append((64 - (prefix + header.size() + 1) % 64) % 64, ' ');
    header.push_back('\n');
    std::string bytes = "\x93NUMPY";
    bytes.push_back(static_cast<char>(major));
    bytes.push_back(0);
    const size_t n = header.size();
    bytes.push_back(static_cast<char>(n & 0xff));
    bytes.push_back(static_cast<char>((n >> 8) & 0xff));
    if (major != 1) {
      bytes.push_back(0);
      bytes.push_back(0);
    }
    bytes += header + payload;
    const std::string path = Path(name);
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
  }
  std::string ErrorOf(const std::string& path) {
    try {
      ReadNpy(path);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
};

TEST_F(NpyTest, WriteThenReadRoundTrips) {
  RowMatrix m(3, 2);
  m << 1, 2, 3, 4.5, -6, 1e-300;
  const std::string path = Path("roundtrip.npy");
  WriteNpy(path, m);
  EXPECT_EQ(ReadNpy(path), m);
}

TEST_F(NpyTest, ReadsFloat32Version2AndOneDimensional) {
  const float f[3] = {1.5f, -2.0f, 3.25f};
  const std::string f32 = Write("f4.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (3, 1), }",
                                std::string(reinterpret_cast<const char*>(f), sizeof f), 2);
  const RowMatrix a = ReadNpy(f32);
  ASSERT_EQ(a.rows(), 3);
  EXPECT_EQ(a(2, 0), 3.25);
  const double d[2] = {7.0, 8.0};
  const std::string one = Write("1d.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }",
                                std::string(reinterpret_cast<const char*>(d), sizeof d));
  const RowMatrix b = ReadNpy(one);
  EXPECT_EQ(b.rows(), 2);
  EXPECT_EQ(b.cols(), 1);
  EXPECT_EQ(b(1, 0), 8.0);
}

TEST_F(NpyTest, RefusesWhatItCannotReadWithTheReason) {
  const std::string eight(16, '\0');
  EXPECT_NE(ErrorOf(Write("be.npy", "{'descr': '>f8', 'fortran_order': False, 'shape': (2,), }", eight)).find("dtype"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("int.npy", "{'descr': '<i8', 'fortran_order': False, 'shape': (2,), }", eight)).find("dtype"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("f.npy", "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 1), }", eight)).find("Fortran"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("3d.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (1, 1, 2), }", eight))
                .find("dimensions"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Write("short.npy", "{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }", eight))
                .find("truncated"),
            std::string::npos);
  const std::string missing = Path("does_not_exist.npy");
  const std::string e = ErrorOf(missing);
  EXPECT_NE(e.find(missing), std::string::npos) << e;
  EXPECT_NE(e.find("cannot open"), std::string::npos) << e;
  const std::string junk = Path("junk.npy");
  std::ofstream(junk) << "hello, not numpy";
  EXPECT_NE(ErrorOf(junk).find("not a .npy"), std::string::npos);
}

TEST_F(NpyTest, ReadsTheBundledDemonstrations) {
  const RowMatrix obs = ReadNpy(std::string(EVB_DATA_DIR) + "/Hopper-v2.observations.npy");
  const RowMatrix act = ReadNpy(std::string(EVB_DATA_DIR) + "/Hopper-v2.actions.npy");
  EXPECT_EQ(obs.rows(), 4000);
  EXPECT_EQ(obs.cols(), 11);
  EXPECT_EQ(act.cols(), 3);
  EXPECT_TRUE(obs.allFinite());
}

}  // namespace
}  // namespace evb
