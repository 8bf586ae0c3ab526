// The relay's fault plan: drop and duplicate rates, delay range, determinism, bad settings.
#include "tools/fault_relay.h"

#include <gtest/gtest.h>

#include "core/base/check.h"

namespace evb::tools {
namespace {

using std::chrono::microseconds;

TEST(FaultPlanTest, RatesAndDelaysFollowTheSettings) {
  FaultSettings s;
  s.drop = 0.2;
  s.duplicate = 0.3;
  s.delay_min = microseconds(1000);
  s.delay_max = microseconds(5000);
  std::mt19937_64 rng(42);
  const int n = 20000;
  int dropped = 0, duplicated = 0;
  for (int i = 0; i < n; ++i) {
    const auto copies = PlanDeliveries(s, rng);
    ASSERT_LE(copies.size(), 2u);
    dropped += copies.empty();
    duplicated += copies.size() == 2;
    for (const auto& d : copies) {
      ASSERT_GE(d.count(), 1000);
      ASSERT_LE(d.count(), 5000);
    }
  }
  // binomial standard deviations: 0.003 and 0.003; 5 sigma bounds
  EXPECT_NEAR(dropped / double(n), 0.2, 0.015);
  EXPECT_NEAR(duplicated / double(n - dropped), 0.3, 0.02);
}

TEST(FaultPlanTest, NoFaultsForwardsEveryMessageOnceAtOnce) {
  FaultSettings s;
  std::mt19937_64 rng(1);
  for (int i = 0; i < 1000; ++i) {
    const auto copies = PlanDeliveries(s, rng);
    ASSERT_EQ(copies.size(), 1u);
    EXPECT_EQ(copies[0].count(), 0);
  }
}

TEST(FaultPlanTest, TheSameSeedGivesTheSamePlan) {
  FaultSettings s;
  s.drop = 0.5;
  s.duplicate = 0.5;
  s.delay_max = microseconds(9000);
  std::mt19937_64 a(3), b(3);
  for (int i = 0; i < 500; ++i) ASSERT_EQ(PlanDeliveries(s, a), PlanDeliveries(s, b));
}

TEST(FaultPlanTest, BadSettingsAreRefusedByName) {
  FaultSettings s;
  s.drop = 1.0;
  EXPECT_THROW(s.Validate(), InputError);
  s.drop = 0;
  s.duplicate = -0.1;
  EXPECT_THROW(s.Validate(), InputError);
  s.duplicate = 0;
  s.delay_min = microseconds(10);
  s.delay_max = microseconds(5);
  try {
    s.Validate();
    FAIL() << "delay range accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--delay-ms"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace evb::tools
