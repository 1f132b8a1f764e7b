// VirtualClock: time moves only through delay_us / advance_us / set_us, and never backwards.
#include "legcal/hal/sim/virtual_clock.hpp"

#include <gtest/gtest.h>

namespace legcal::test {
namespace {

TEST(VirtualClock, DelayAdvancesAndIsAccountedSeparately) {
  hal::sim::VirtualClock clock(500);
  EXPECT_EQ(clock.now_us(), 500U);
  clock.delay_us(1000);
  clock.advance_us(20);
  EXPECT_EQ(clock.now_us(), 1520U);
  EXPECT_EQ(clock.delayed_us(), 1000U);
}

TEST(VirtualClock, SetRefusesToGoBackwards) {
  hal::sim::VirtualClock clock(100);
  EXPECT_FALSE(clock.set_us(99));
  EXPECT_EQ(clock.now_us(), 100U);
  EXPECT_TRUE(clock.set_us(5000));
  EXPECT_EQ(clock.now_us(), 5000U);
}

}  // namespace
}  // namespace legcal::test
