// Each HIL path as a full plug-in calibration through legcald (tests/hil/plugin.sh): the replay fake, i.e. the
// firmware's linux board playing a recording, on the kernel's CAN / USB gadget / uhid stack; legcald finding it
// through SocketCAN or hidapi (hidraw and libusb backends); push, Ack and read-back; then the same under link faults
// and a fresh boot of the device to check what it holds. The suites' names put each case in its path's guest boot
// (tests/hil/init selects HilVcan*, HilSja1000*, HilUsbGadget*, HilUhid*).
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "hil_util.hpp"

namespace {

// The programs under test: LEGCAL_HIL_TOOLS (set by tests/hil/run.sh from the host's environment; tools/run test
// points it at the optimised build/guest/bin) or, without it, the ones built with this binary.
std::string tool(const char* name, const char* built_here) {
  const char* dir = std::getenv("LEGCAL_HIL_TOOLS");
  return dir != nullptr && *dir != '\0' ? std::string(dir) + "/" + name : std::string(built_here);
}

int plugin(const std::string& kind, const std::string& recording = "") {
  const std::string cmd = std::string("bash ") + LEGCAL_HIL_PLUGIN_SH + " " + tool("legcal", LEGCAL_CLI_EXE) + " " +
                          tool("legcald", LEGCALD_EXE) + " " + tool("legcal-hub-linux", LEGCAL_HUB_LINUX_EXE) + " " +
                          kind + (recording.empty() ? "" : " '" + recording + "'");
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

#define SKIP_OUTSIDE_GUEST()                                           \
  do {                                                                 \
    if (!legcal::hil::in_guest()) {                                    \
      GTEST_SKIP() << "runs in the HIL guest (tests/hil/run.sh) only"; \
    }                                                                  \
  } while (0)

TEST(HilVcanPlugin, CanFdPlugInCalibrationThroughLegcald) {
  SKIP_OUTSIDE_GUEST();
  EXPECT_EQ(plugin("can_fd"), 0);
}

TEST(HilSja1000Plugin, ClassicCanPlugInCalibrationThroughLegcald) {
  SKIP_OUTSIDE_GUEST();
  EXPECT_EQ(plugin("can_classic"), 0);
}

TEST(HilUsbGadgetPlugin, XioRecordingThroughHidapiHidraw) {
  SKIP_OUTSIDE_GUEST();
  EXPECT_EQ(plugin("hidraw", LEGCAL_XIO_DIR), 0);
}

TEST(HilUsbGadgetPlugin, XioRecordingThroughHidapiLibusb) {
  SKIP_OUTSIDE_GUEST();
  EXPECT_EQ(plugin("libusb", LEGCAL_XIO_DIR), 0);
}

TEST(HilUhidPlugin, UhidPlugInCalibrationThroughLegcald) {
  SKIP_OUTSIDE_GUEST();
  EXPECT_EQ(plugin("uhid"), 0);
}

}  // namespace
