// Helpers of the guest-side HIL tests: skip on a host without the kernel device, fail inside the guest
// (tests/hil/init sets LEGCAL_HIL_GUEST), waits bounded by a deadline, and finding a hidraw node by its ids.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include <dirent.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include "legcal/proto/messages.hpp"

namespace legcal::hil {

inline bool in_guest() {
  return std::getenv("LEGCAL_HIL_GUEST") != nullptr;
}

/// In a test body: skips on the host when the kernel facility is missing, fails in the HIL guest.
#define HIL_REQUIRE(cond, what)                                                                           \
  do {                                                                                                    \
    if (!(cond)) {                                                                                        \
      if (::legcal::hil::in_guest()) {                                                                    \
        FAIL() << (what) << " is missing in the HIL guest";                                               \
      }                                                                                                   \
      GTEST_SKIP() << (what) << " is absent here; this test runs in the QEMU guest (ctest -R '^hil\\.')"; \
    }                                                                                                     \
  } while (0)

/// The value, or fallback when e holds an error.
template <typename T, typename E>
T or_default(const Expected<T, E>& e, T fallback) {
  return e ? *e : fallback;
}

inline bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0;
}

inline double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// Calls poll() until it returns true or timeout_s passes (then false); sleeps 100 us between tries.
template <typename F>
bool wait_until(F&& poll, double timeout_s) {
  const double end = now_s() + timeout_s;
  for (;;) {
    if (poll()) {
      return true;
    }
    if (now_s() > end) {
      return false;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(100));
  }
}

/// /dev/hidrawN of the HID device with these ids (HID_ID in its uevent), or "" when there is none.
inline std::string find_hidraw(std::uint16_t bus, std::uint32_t vendor, std::uint32_t product) {
  char want[64];
  std::snprintf(want, sizeof want, "HID_ID=%04X:%08X:%08X", bus, vendor, product);
  std::string found;
  DIR* d = ::opendir("/sys/class/hidraw");
  if (d == nullptr) {
    return found;
  }
  while (const dirent* e = ::readdir(d)) {
    if (e->d_name[0] == '.') {
      continue;
    }
    const std::string uevent = std::string("/sys/class/hidraw/") + e->d_name + "/device/uevent";
    if (FILE* f = std::fopen(uevent.c_str(), "r")) {
      char line[128];
      while (std::fgets(line, sizeof line, f) != nullptr) {
        if (std::strncmp(line, want, std::strlen(want)) == 0) {
          found = std::string("/dev/") + e->d_name;
        }
      }
      std::fclose(f);
    }
  }
  ::closedir(d);
  return found;
}

/// A SampleFrame with recognisable contents (the biggest message the hub streams).
inline proto::SampleFrame test_sample(std::uint32_t seq) {
  proto::SampleFrame s;
  s.sample_seq = seq;
  s.timestamp_us = 1000000ULL + 10000ULL * seq;
  for (std::size_t i = 0; i < s.imu.size(); ++i) {
    s.imu[i].acc_mps2 = {0.1F * static_cast<float>(i), 9.81F, -0.5F};
    s.imu[i].gyr_rad_s = {0.01F, -0.02F, 0.03F * static_cast<float>(seq % 7)};
    s.imu[i].flags = static_cast<std::uint8_t>(i);
  }
  return s;
}

}  // namespace legcal::hil
