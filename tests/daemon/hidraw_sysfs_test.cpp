// The hidraw bus scan legcald uses instead of hidapi-hidraw's hid_enumerate (hidraw_sysfs.hpp says why): the uevent
// and report descriptor parsers, and a scan over a fake sysfs tree that holds a half-removed node.
#include "legcal/link/hidraw_sysfs.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include "legcal/proto/hid.hpp"

namespace legcal::link {
namespace {

// What the kernel writes for a USB HID device (hid_uevent in drivers/hid/hid-core.c, DRIVER from the driver core).
constexpr const char* kUevent =
    "DRIVER=hid-generic\n"
    "HID_ID=0003:00001209:0000CA1B\n"
    "HID_NAME=legcal hub\n"
    "HID_PHYS=usb-dummy_hcd.0-1/input0\n"
    "HID_UNIQ=LC-0042\n"
    "MODALIAS=hid:b0003g0001v00001209p0000CA1B\n";

TEST(HidUevent, ReadsIdsAndSerialFromTheKernelsFormat) {
  const auto u = parse_hid_uevent(kUevent);
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->bus, 0x0003);
  EXPECT_EQ(u->vid, 0x1209);
  EXPECT_EQ(u->pid, 0xCA1B);
  EXPECT_EQ(u->uniq, "LC-0042");
}

TEST(HidUevent, EmptyUniqAndNoFinalNewline) {
  const auto u = parse_hid_uevent("HID_UNIQ=\nHID_ID=0005:0000045E:000002E0");
  ASSERT_TRUE(u.has_value());
  EXPECT_EQ(u->bus, 0x0005);
  EXPECT_EQ(u->vid, 0x045E);
  EXPECT_EQ(u->pid, 0x02E0);
  EXPECT_EQ(u->uniq, "");
}

TEST(HidUevent, RefusesAMissingOrMalformedId) {
  const char* bad[] = {
      "",                                  // a node read after its device went: nothing
      "DRIVER=hid-generic\nHID_UNIQ=x\n",  // no HID_ID
      "HID_ID=0003:00001209\n",            // product missing
      "HID_ID=0003:1209:CA1B\n",           // fields not zero-padded to the kernel's widths
      "HID_ID=0003:00001209:0000CA1B0\n",  // trailing digit
      "HID_ID=0003:0000120G:0000CA1B\n",   // not hex
      "HID_ID=0003:+0001209:0000CA1B\n",   // a sign is not a digit
      "HID_ID=0003:00011209:0000CA1B\n",   // vendor beyond 16 bits
      "HID_ID=0003:00001209:0000CA1B \n",  // trailing space
      "HID_ID 0003:00001209:0000CA1B\n",   // no '='
  };
  for (const char* text : bad) {
    EXPECT_FALSE(parse_hid_uevent(text).has_value()) << '"' << text << '"';
  }
}

TEST(ReportDescriptor, FirstUsagePageOfTheHubsDescriptor) {
  const auto& d = proto::kHidReportDescriptor;
  EXPECT_EQ(first_usage_page(Span<const std::uint8_t>(d.data(), d.size())), std::optional<std::uint16_t>(0xFF00));
}

TEST(ReportDescriptor, ItemSizesLongItemsAndTruncation) {
  // A boot mouse's opening: Usage Page (Generic Desktop) as a 1-byte item.
  const std::uint8_t mouse[] = {0x05, 0x01, 0x09, 0x02, 0xA1, 0x01};
  EXPECT_EQ(first_usage_page(mouse), std::optional<std::uint16_t>(0x0001));
  // Usage items (local, 0x09/0x0A) and a 4-byte item come before the page; a long item (0xFE) is stepped over whole.
  const std::uint8_t mixed[] = {0x09, 0x01, 0x0A, 0x34, 0x12, 0xFE, 0x02, 0x10,
                                0x05, 0x07, 0x07, 0x0C, 0x00, 0x00, 0x00};
  EXPECT_EQ(first_usage_page(mixed), std::optional<std::uint16_t>(0x000C));
  // No usage page at all, or cut inside an item: nothing.
  const std::uint8_t none[] = {0x09, 0x01, 0xA1, 0x01, 0xC0};
  EXPECT_FALSE(first_usage_page(none).has_value());
  const std::uint8_t cut[] = {0x09, 0x01, 0x06, 0x00};
  EXPECT_FALSE(first_usage_page(cut).has_value());
  const std::uint8_t cut_long[] = {0xFE, 0x04};
  EXPECT_FALSE(first_usage_page(cut_long).has_value());
  EXPECT_FALSE(first_usage_page(Span<const std::uint8_t>()).has_value());
}

class FakeSysfs : public ::testing::Test {
 protected:
  void SetUp() override {
    char tmpl[] = "/tmp/legcal-hidraw-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    root_ = tmpl;
    class_dir_ = root_ + "/class/hidraw";
    ASSERT_EQ(std::system(("mkdir -p '" + class_dir_ + "'").c_str()), 0);
  }
  void TearDown() override { (void)std::system(("rm -rf '" + root_ + "'").c_str()); }

  /// A hidraw node; an empty uevent or descriptor means that file is absent.
  void add(const std::string& name, const std::string& uevent, const std::vector<std::uint8_t>& descriptor) {
    const std::string dir = class_dir_ + "/" + name + "/device";
    ASSERT_EQ(std::system(("mkdir -p '" + dir + "'").c_str()), 0);
    if (!uevent.empty()) {
      write(dir + "/uevent", uevent.data(), uevent.size());
    }
    if (!descriptor.empty()) {
      write(dir + "/report_descriptor", descriptor.data(), descriptor.size());
    }
  }
  static void write(const std::string& path, const void* data, std::size_t size) {
    FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr) << path;
    ASSERT_EQ(std::fwrite(data, 1, size, f), size);
    std::fclose(f);
  }
  static std::vector<std::uint8_t> hub_descriptor() {
    return {proto::kHidReportDescriptor.begin(), proto::kHidReportDescriptor.end()};
  }
  std::string root_;
  std::string class_dir_;
};

TEST_F(FakeSysfs, ListsMatchingNodesInNumericOrderAndSkipsHalfRemovedOnes) {
  add("hidraw10", kUevent, hub_descriptor());
  add("hidraw2", kUevent, {0x05, 0x01, 0x09, 0x02});  // the hub's ids with a mouse's page: listed with its page
  add("hidraw3", "HID_ID=0003:0000046D:0000C077\nHID_UNIQ=\n", {0x05, 0x01});  // another vendor
  add("hidraw4", "", hub_descriptor());  // the device went between readdir and reading its uevent
  add("hidraw5", kUevent, {});           // ... or between its uevent and its descriptor
  add("hidraw6", "HID_ID=garbage\n", hub_descriptor());
  add("input7", kUevent, hub_descriptor());   // not a hidraw node
  add("hidrawX", kUevent, hub_descriptor());  // nor this
  const auto list = scan_hidraw_sysfs(class_dir_, "/dev", 0x1209, 0xCA1B);
  ASSERT_EQ(list.size(), 3U);
  EXPECT_EQ(list[0].path, "/dev/hidraw2");
  EXPECT_EQ(list[0].usage_page, 0x0001);
  EXPECT_EQ(list[1].path, "/dev/hidraw5");
  EXPECT_EQ(list[1].usage_page, 0);  // no descriptor: kept, as hidapi keeps an interface it cannot read
  EXPECT_EQ(list[2].path, "/dev/hidraw10");
  EXPECT_EQ(list[2].usage_page, 0xFF00);
  for (const HidDeviceEntry& e : list) {
    EXPECT_EQ(e.vid, 0x1209);
    EXPECT_EQ(e.pid, 0xCA1B);
    EXPECT_EQ(e.serial, "LC-0042");
  }
}

TEST_F(FakeSysfs, ZeroIdsMatchAnyDeviceAndAMissingClassDirIsEmpty) {
  add("hidraw0", kUevent, hub_descriptor());
  add("hidraw1", "HID_ID=0003:0000046D:0000C077\n", {0x05, 0x01});
  EXPECT_EQ(scan_hidraw_sysfs(class_dir_, "/dev", 0, 0).size(), 2U);
  EXPECT_EQ(scan_hidraw_sysfs(class_dir_, "/dev", 0x046D, 0).size(), 1U);
  EXPECT_EQ(scan_hidraw_sysfs(class_dir_, "/dev", 0, 0xCA1B).size(), 1U);
  EXPECT_TRUE(scan_hidraw_sysfs(root_ + "/no-such-dir", "/dev", 0, 0).empty());
}

}  // namespace
}  // namespace legcal::link
