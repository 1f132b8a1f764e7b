// read() on register values written here, not by the emulator: the data registers' bytes come from this file and
// the expected SI values from the datasheet's sensitivity tables (DS-000189 rev 1.3: table 1 gyroscope, table 2
// accelerometer, section 8 TEMP_OUT, section 3.3 and the AK09916's 0.15 uT/LSB with the magnetometer's axes as in
// the datasheet's orientation figure: X along the chip's X, Y and Z opposite). The emulator still runs the chip's
// start-up and data-ready; a scale that the emulator and the driver got wrong together fails here.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "icm20948_rig.hpp"

namespace legcal::test {
namespace {

using firmware::sensing::ImuConfig;

/// The emulated chip, except that a burst read of bank 0 from ACCEL_XOUT_H returns `data` (accel, gyro, temp, then
/// the AK09916 block ST1, HXL..HZH, TMPS, ST2 as the chip's EXT_SLV_SENS_DATA registers hold it).
class GoldenDataBus final : public hal::ImuBus {
 public:
  explicit GoldenDataBus(hal::ImuBus& chip) : chip_(chip) {}
  std::vector<std::uint8_t> data;

  hal::Result<void> read_registers(std::uint8_t reg, Span<std::uint8_t> out) noexcept override {
    if (bank_ == 0 && reg == ds::kAccelXoutH) {
      for (std::size_t i = 0; i < out.size(); ++i) {
        out[i] = i < data.size() ? data[i] : 0;
      }
      return {};
    }
    return chip_.read_registers(reg, out);
  }
  hal::Result<void> write_register(std::uint8_t reg, std::uint8_t value) noexcept override {
    if (reg == ds::kRegBankSel) {
      bank_ = static_cast<std::uint8_t>((value >> 4U) & 0x03U);  // REG_BANK_SEL: USER_BANK in bits 5:4
    }
    return chip_.write_register(reg, value);
  }

 private:
  hal::ImuBus& chip_;
  std::uint8_t bank_ = 0xFF;
};

void put_be16(std::vector<std::uint8_t>& v, std::int16_t x) {
  const auto u = static_cast<std::uint16_t>(x);
  v.push_back(static_cast<std::uint8_t>(u >> 8U));
  v.push_back(static_cast<std::uint8_t>(u & 0xFFU));
}
void put_le16(std::vector<std::uint8_t>& v, std::int16_t x) {
  const auto u = static_cast<std::uint16_t>(x);
  v.push_back(static_cast<std::uint8_t>(u & 0xFFU));
  v.push_back(static_cast<std::uint8_t>(u >> 8U));
}

struct Golden {
  int acc_range_g;
  int gyr_range_dps;
  std::array<std::int16_t, 3> acc_raw;
  std::array<double, 3> acc_mps2;  // raw / (LSB/g) * 9.80665, worked out by hand
  std::array<std::int16_t, 3> gyr_raw;
  std::array<double, 3> gyr_rad_s;  // raw / (LSB/dps) * pi / 180
};

// Table 2: 16384, 8192, 4096, 2048 LSB/g; table 1: 131, 65.5, 32.8, 16.4 LSB/(deg/s).
const Golden kCases[] = {
    {2,
     250,
     {16384, -8192, 1638},
     {9.80665, -4.903325, 0.980426},
     {131, -13100, 26200},
     {0.0174533, -1.745329, 3.490659}},
    {4, 500, {8192, -16384, 819}, {9.80665, -19.6133, 0.980426}, {655, -6550, 32750}, {0.174533, -1.745329, 8.726646}},
    {8,
     1000,
     {4096, -2048, 32000},
     {9.80665, -4.903325, 76.61445},
     {328, -3280, 16400},
     {0.174533, -1.745329, 8.726646}},
    {16,
     2000,
     {2048, -4096, 16384},
     {9.80665, -19.6133, 78.4532},
     {16400, -8200, 164},
     {17.453293, -8.726646, 0.174533}},
};

TEST(Icm20948Golden, AccelerometerAndGyroscopeScaleAsTheDatasheetTablesSay) {
  for (const Golden& g : kCases) {
    Rig rig(false);
    GoldenDataBus bus(rig.emu);
    firmware::drivers::Icm20948 imu(bus, rig.clock);
    for (std::int16_t a : g.acc_raw) {
      put_be16(bus.data, a);
    }
    for (std::int16_t w : g.gyr_raw) {
      put_be16(bus.data, w);
    }
    put_be16(bus.data, 0);  // TEMP_OUT
    ImuConfig c;
    c.acc_range_g = static_cast<std::uint8_t>(g.acc_range_g);
    c.gyr_range_dps = static_cast<std::uint16_t>(g.gyr_range_dps);
    ASSERT_TRUE(imu.start(c).has_value()) << g.acc_range_g << " g";
    rig.clock.advance_us(10000);
    const auto r = imu.read();
    ASSERT_TRUE(r.has_value()) << firmware::sensing::to_string(r.error());
    // Float output and six-digit expectations: 1e-5 relative (a scale off by one table row is 50-100 %).
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(r->acc_mps2[i], g.acc_mps2[i], 1e-5 * std::max(1.0, std::abs(g.acc_mps2[i])))
          << g.acc_range_g << " g, axis " << i;
      EXPECT_NEAR(r->gyr_rad_s[i], g.gyr_rad_s[i], 1e-5 * std::max(1.0, std::abs(g.gyr_rad_s[i])))
          << g.gyr_range_dps << " dps, axis " << i;
    }
    EXPECT_EQ(r->saturated_axes, 0);
  }
}

TEST(Icm20948Golden, FullScaleCountsAreFlaggedAsSaturated) {
  Rig rig(false);
  GoldenDataBus bus(rig.emu);
  firmware::drivers::Icm20948 imu(bus, rig.clock);
  for (std::int16_t a : {std::int16_t{32767}, std::int16_t{100}, std::int16_t{-100}}) {
    put_be16(bus.data, a);
  }
  for (std::int16_t w : {std::int16_t{100}, std::int16_t{-32768}, std::int16_t{100}}) {
    put_be16(bus.data, w);
  }
  put_be16(bus.data, 0);
  ASSERT_TRUE(imu.start(ImuConfig{}).has_value());
  rig.clock.advance_us(10000);
  const auto r = imu.read();
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->saturated_axes, 0x01 | 0x10);  // accel X, gyro Y
  EXPECT_NEAR(r->acc_mps2[0], 32767.0 / 2048.0 * 9.80665, 1e-3);
}

TEST(Icm20948Golden, TemperatureAndMagnetometerScaleAsTheDatasheetSays) {
  Rig rig(false);
  GoldenDataBus bus(rig.emu);
  firmware::drivers::Icm20948 imu(bus, rig.clock);
  for (int i = 0; i < 6; ++i) {
    put_be16(bus.data, 100);
  }
  put_be16(bus.data, 3339);  // TEMP_degC = TEMP_OUT / 333.87 + 21 = 31.0010
  bus.data.push_back(0x01);  // ST1: DRDY
  put_le16(bus.data, 100);   // HX: 15 uT
  put_le16(bus.data, -200);  // HY: -30 uT on the AK09916's Y, the chip's -Y
  put_le16(bus.data, 300);   // HZ: 45 uT on the AK09916's Z, the chip's -Z
  bus.data.push_back(0x00);  // TMPS
  bus.data.push_back(0x00);  // ST2: no overflow
  ASSERT_TRUE(imu.start(ImuConfig{}).has_value());
  rig.clock.advance_us(10000);
  const auto r = imu.read();
  ASSERT_TRUE(r.has_value());
  EXPECT_NEAR(r->temperature_c, 31.0010, 1e-3);
  ASSERT_TRUE(r->mag_valid);
  EXPECT_NEAR(r->mag_ut[0], 15.0, 1e-4);
  EXPECT_NEAR(r->mag_ut[1], 30.0, 1e-4);
  EXPECT_NEAR(r->mag_ut[2], -45.0, 1e-4);
}

TEST(Icm20948Golden, MagnetometerOverflowIsNotAReading) {
  Rig rig(false);
  GoldenDataBus bus(rig.emu);
  firmware::drivers::Icm20948 imu(bus, rig.clock);
  for (int i = 0; i < 7; ++i) {
    put_be16(bus.data, 100);
  }
  bus.data.push_back(0x01);
  for (int i = 0; i < 3; ++i) {
    put_le16(bus.data, 4000);
  }
  bus.data.push_back(0x00);
  bus.data.push_back(0x08);  // ST2: HOFL
  ASSERT_TRUE(imu.start(ImuConfig{}).has_value());
  rig.clock.advance_us(10000);
  const auto r = imu.read();
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->mag_valid);
}

}  // namespace
}  // namespace legcal::test
