// legcal/util/hex.hpp and its host forms: the text of records, frames and device serials.
#include "legcal/util/hex.hpp"

#include <gtest/gtest.h>

#include "legcal/io/hex.hpp"

namespace legcal {
namespace {

TEST(Hex, BytesRoundTripInLowerCaseTwoDigitsAByte) {
  const std::vector<std::uint8_t> b = {0x00, 0x0f, 0xa5, 0xff, 0x10};
  const std::string text = io::to_hex(b);
  EXPECT_EQ(text, "000fa5ff10");
  std::vector<std::uint8_t> back;
  ASSERT_TRUE(io::from_hex(text, &back));
  EXPECT_EQ(back, b);
  ASSERT_TRUE(io::from_hex("A5fF", &back));  // either case is read
  EXPECT_EQ(back, (std::vector<std::uint8_t>{0xa5, 0xff}));
  ASSERT_TRUE(io::from_hex("", &back));
  EXPECT_TRUE(back.empty());
}

TEST(Hex, TextThatIsNotWholeBytesOfDigitsIsRefused) {
  std::vector<std::uint8_t> out = {1, 2};
  EXPECT_FALSE(io::from_hex("abc", &out));  // odd
  EXPECT_TRUE(out.empty());
  EXPECT_FALSE(io::from_hex("0g", &out));
  EXPECT_FALSE(io::from_hex(" f", &out));
  EXPECT_FALSE(io::from_hex("+f", &out));
  std::uint8_t small[1];
  EXPECT_EQ(hex_decode(Span<const char>("abcd", 4), Span<std::uint8_t>(small)), -1);  // no room
  char two[2];
  const std::uint8_t bytes[2] = {1, 2};
  EXPECT_FALSE(hex_encode(Span<const std::uint8_t>(bytes), Span<char>(two)));
}

TEST(Hex, ASerialIsSixteenDigitsWithItsLeadingZeros) {
  EXPECT_EQ(io::serial_text(0), "0000000000000000");
  EXPECT_EQ(io::serial_text(0xCAFE0001ULL), "00000000cafe0001");
  EXPECT_EQ(io::serial_text(0x4C43123456789ABCULL), "4c43123456789abc");
  char buf[kSerialHexDigits];  // no room for the NUL
  EXPECT_FALSE(serial_hex(1, Span<char>(buf)));
}

}  // namespace
}  // namespace legcal
