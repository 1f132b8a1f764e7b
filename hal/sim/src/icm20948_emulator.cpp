#include "legcal/hal/sim/icm20948_emulator.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace legcal::hal::sim {

namespace {

// The emulator's own reading of DS-000189 (kept apart from the driver's table on purpose).
constexpr std::uint8_t kBankSel = 0x7F;
// bank 0
constexpr std::uint8_t kWhoAmI = 0x00;
constexpr std::uint8_t kUserCtrl = 0x03;
constexpr std::uint8_t kLpConfig = 0x05;
constexpr std::uint8_t kPwrMgmt1 = 0x06;
constexpr std::uint8_t kPwrMgmt2 = 0x07;
constexpr std::uint8_t kI2cMstStatus = 0x17;
constexpr std::uint8_t kIntStatus = 0x19;
constexpr std::uint8_t kIntStatus1 = 0x1A;
constexpr std::uint8_t kIntStatus3 = 0x1C;
constexpr std::uint8_t kAccelOut = 0x2D;
constexpr std::uint8_t kGyroOut = 0x33;
constexpr std::uint8_t kTempOut = 0x39;
constexpr std::uint8_t kExtSens = 0x3B;
constexpr std::uint8_t kExtSensLast = 0x52;
// bank 1
constexpr std::uint8_t kSelfTestGyro = 0x02;
constexpr std::uint8_t kSelfTestAccel = 0x0E;
// bank 2
constexpr std::uint8_t kGyroDiv = 0x00;
constexpr std::uint8_t kGyroConfig1 = 0x01;
constexpr std::uint8_t kGyroConfig2 = 0x02;
constexpr std::uint8_t kAccelDiv1 = 0x10;
constexpr std::uint8_t kAccelDiv2 = 0x11;
constexpr std::uint8_t kAccelConfig = 0x14;
constexpr std::uint8_t kAccelConfig2 = 0x15;
// bank 3
constexpr std::uint8_t kMstDelayCtrl = 0x02;
constexpr std::uint8_t kSlv0Addr = 0x03;
constexpr std::uint8_t kSlv0Reg = 0x04;
constexpr std::uint8_t kSlv0Ctrl = 0x05;
constexpr std::uint8_t kSlv4Addr = 0x13;
constexpr std::uint8_t kSlv4Reg = 0x14;
constexpr std::uint8_t kSlv4Ctrl = 0x15;
constexpr std::uint8_t kSlv4Do = 0x16;
constexpr std::uint8_t kSlv4Di = 0x17;
// AK09916
constexpr std::uint8_t kMagAddress = 0x0C;
constexpr std::uint8_t kMagWia1 = 0x00;
constexpr std::uint8_t kMagWia2 = 0x01;
constexpr std::uint8_t kMagSt1 = 0x10;
constexpr std::uint8_t kMagHxl = 0x11;
constexpr std::uint8_t kMagSt2 = 0x18;
constexpr std::uint8_t kMagCntl2 = 0x31;
constexpr std::uint8_t kMagCntl3 = 0x32;

constexpr double kGyroBase_hz = 1100.0;
constexpr double kAccelBase_hz = 1125.0;
constexpr double kGyroUnfiltered_hz = 9000.0;
constexpr double kAccelUnfiltered_hz = 4500.0;
constexpr std::uint64_t kStartUp_us = 35000;
constexpr double kGravity_mps2 = 9.80665;
constexpr double kDegPerRad = 180.0 / 3.141592653589793;
constexpr std::array<double, 4> kAccelLsbPerG{16384.0, 8192.0, 4096.0, 2048.0};
constexpr std::array<double, 4> kGyroLsbPerDps{131.0, 65.5, 32.8, 16.4};
constexpr double kTempLsbPerC = 333.87;
constexpr double kTempOffset_c = 21.0;
constexpr double kMagUtPerLsb = 0.15;
constexpr double kMagOverflow_ut = 4912.0;
constexpr std::array<double, 3> kMagAxisSign{1.0, -1.0, -1.0};  // AK09916 axes in the package
constexpr std::uint64_t kMaxCatchUpTicks = 4096;                // older ticks leave no trace in the registers

}  // namespace

Icm20948Emulator::Icm20948Emulator(const hal::Clock& clock, MotionSource motion) noexcept
    : clock_(clock), motion_(motion) {
  set_noise(noise_);
  load_defaults();
  mag_regs_[kMagWia1] = 0x48;
}

void Icm20948Emulator::set_noise(const Noise& noise) noexcept {
  noise_ = noise;
  rng_state_ = noise.seed != 0 ? noise.seed : 1;
  have_spare_ = false;
}

void Icm20948Emulator::set_self_test(const SelfTestModel& model) noexcept {
  self_test_ = model;
  for (std::size_t i = 0; i < 3; ++i) {
    regs_[1][kSelfTestGyro + i] = model.gyr_codes[i];
    regs_[1][kSelfTestAccel + i] = model.acc_codes[i];
  }
}

void Icm20948Emulator::set_reset_window(std::uint32_t duration_us, ResetWindow behaviour) noexcept {
  reset_window_us_ = duration_us;
  reset_behaviour_ = behaviour;
}

void Icm20948Emulator::set_who_am_i(std::uint8_t value) noexcept {
  who_am_i_ = value;
  regs_[0][kWhoAmI] = value;
}

double Icm20948Emulator::factory_response_lsb(std::uint8_t code) noexcept {
  return code == 0 ? 0.0 : 2620.0 * std::pow(1.01, static_cast<double>(code) - 1.0);
}

void Icm20948Emulator::load_defaults() noexcept {
  for (auto& bank : regs_) {
    bank.fill(0);
  }
  bank_ = 0;
  regs_[0][kWhoAmI] = who_am_i_;
  regs_[0][kLpConfig] = 0x40;
  regs_[0][kPwrMgmt1] = 0x41;
  regs_[2][kGyroConfig1] = 0x01;
  regs_[2][kAccelConfig] = 0x01;
  set_self_test(self_test_);
  slv4_pending_ = false;
  gyro_ticks_done_ = 0;
  accel_ticks_done_ = 0;
}

bool Icm20948Emulator::asleep() const noexcept {
  return (regs_[0][kPwrMgmt1] & 0x40U) != 0;
}

bool Icm20948Emulator::in_reset(std::uint64_t now) const noexcept {
  return reset_pending_forever_ || now < reset_until_us_;
}

std::uint8_t Icm20948Emulator::peek(std::uint8_t bank, std::uint8_t reg) const noexcept {
  if (reg == kBankSel) {
    return static_cast<std::uint8_t>(bank_ << 4U);
  }
  return regs_[bank & 3U][reg & 0x7FU];
}

std::uint8_t Icm20948Emulator::peek_mag(std::uint8_t reg) const noexcept {
  if (reg == kMagWia2) {
    return mag_wia2_;
  }
  return reg < mag_regs_.size() ? mag_regs_[reg] : 0;
}

bool Icm20948Emulator::nak_hit(std::uint8_t reg, std::size_t length, bool write) noexcept {
  bool hit = false;
  for (ActiveNak& n : naks_) {
    const auto dir = static_cast<std::uint8_t>(n.rule.access);
    if ((dir & (write ? 2U : 1U)) == 0) {
      continue;
    }
    const bool bank_ok = n.rule.bank == kAnyBank || n.rule.bank == bank_ || n.rule.reg == kBankSel;
    const bool covers = n.rule.reg >= reg && n.rule.reg < reg + length;
    if (!bank_ok || !covers) {
      continue;
    }
    const std::uint32_t k = n.seen;
    n.seen = n.seen < UINT32_MAX ? n.seen + 1 : n.seen;
    if (k >= n.rule.after && (n.rule.count == kForever || k - n.rule.after < n.rule.count)) {
      hit = true;
    }
  }
  return hit;
}

// ---------------------------------------------------------------------------------------------- time and data --

double Icm20948Emulator::gyro_period_us() const noexcept {
  if ((regs_[2][kGyroConfig1] & 0x01U) == 0) {
    return 1e6 / kGyroUnfiltered_hz;
  }
  return 1e6 * (1.0 + regs_[2][kGyroDiv]) / kGyroBase_hz;
}

double Icm20948Emulator::accel_period_us() const noexcept {
  if ((regs_[2][kAccelConfig] & 0x01U) == 0) {
    return 1e6 / kAccelUnfiltered_hz;
  }
  const unsigned div = ((regs_[2][kAccelDiv1] & 0x0FU) << 8U) | regs_[2][kAccelDiv2];
  return 1e6 * (1.0 + div) / kAccelBase_hz;
}

void Icm20948Emulator::restart_grid(std::uint64_t now) noexcept {
  grid_anchor_us_ = now;
  gyro_ticks_done_ = 0;
  accel_ticks_done_ = 0;
}

double Icm20948Emulator::gaussian() noexcept {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  auto uniform = [this]() {
    // xorshift64*: small, deterministic across platforms
    rng_state_ ^= rng_state_ >> 12U;
    rng_state_ ^= rng_state_ << 25U;
    rng_state_ ^= rng_state_ >> 27U;
    const std::uint64_t r = rng_state_ * 0x2545F4914F6CDD1DULL;
    return (static_cast<double>(r >> 11U) + 0.5) / 9007199254740992.0;
  };
  const double u1 = uniform();
  const double u2 = uniform();
  const double radius = std::sqrt(-2.0 * std::log(u1));
  spare_ = radius * std::sin(2.0 * 3.141592653589793 * u2);
  have_spare_ = true;
  return radius * std::cos(2.0 * 3.141592653589793 * u2);
}

void Icm20948Emulator::put16(std::uint8_t reg, double value_lsb, bool force_full_scale) noexcept {
  double v = std::nearbyint(value_lsb);
  v = std::clamp(v, -32768.0, 32767.0);
  if (force_full_scale) {
    v = 32767.0;
  }
  const auto raw = static_cast<std::uint16_t>(static_cast<std::int16_t>(v));
  regs_[0][reg] = static_cast<std::uint8_t>(raw >> 8U);
  regs_[0][reg + 1U] = static_cast<std::uint8_t>(raw & 0xFFU);
}

void Icm20948Emulator::sample_gyro(std::uint64_t t) noexcept {
  if (stuck_ || (regs_[0][kPwrMgmt2] & 0x07U) == 0x07U) {
    return;
  }
  const MotionSample m = motion_.at(t);
  const unsigned fs = (regs_[2][kGyroConfig1] >> 1U) & 0x03U;
  const double lsb_per_dps = kGyroLsbPerDps[fs];
  for (std::size_t i = 0; i < 3; ++i) {
    double rate = m.angular_rate_rad_s[i];
    if (noise_.enabled) {
      rate += noise_.gyr_sigma_rad_s * gaussian();
    }
    double lsb = rate * kDegPerRad * lsb_per_dps;
    if ((regs_[2][kGyroConfig2] & (0x20U >> i)) != 0) {
      lsb += factory_response_lsb(self_test_.gyr_codes[i]) * self_test_.gyr_scale[i] / static_cast<double>(1U << fs);
    }
    put16(static_cast<std::uint8_t>(kGyroOut + 2 * i), lsb, (forced_saturation_ & (8U << i)) != 0);
  }
}

void Icm20948Emulator::sample_accel(std::uint64_t t) noexcept {
  if (stuck_) {
    return;
  }
  const MotionSample m = motion_.at(t);
  if ((regs_[0][kPwrMgmt2] & 0x38U) != 0x38U) {
    const unsigned fs = (regs_[2][kAccelConfig] >> 1U) & 0x03U;
    const double lsb_per_g = kAccelLsbPerG[fs];
    for (std::size_t i = 0; i < 3; ++i) {
      double f = m.specific_force_mps2[i];
      if (noise_.enabled) {
        f += noise_.acc_sigma_mps2 * gaussian();
      }
      double lsb = f / kGravity_mps2 * lsb_per_g;
      if ((regs_[2][kAccelConfig2] & (0x10U >> i)) != 0) {
        lsb += factory_response_lsb(self_test_.acc_codes[i]) * self_test_.acc_scale[i] / static_cast<double>(1U << fs);
      }
      put16(static_cast<std::uint8_t>(kAccelOut + 2 * i), lsb, (forced_saturation_ & (1U << i)) != 0);
    }
  }
  if ((regs_[0][kPwrMgmt1] & 0x08U) == 0) {  // TEMP_DIS
    put16(kTempOut, (m.temperature_c - kTempOffset_c) * kTempLsbPerC, false);
  }
}

void Icm20948Emulator::advance(std::uint64_t now) noexcept {
  if (asleep() || in_reset(now) || now < grid_anchor_us_) {
    return;
  }
  const std::uint64_t data_from = awake_since_us_ + kStartUp_us;
  const double elapsed = static_cast<double>(now - grid_anchor_us_);

  const double pg = gyro_period_us();
  const auto gyro_due = static_cast<std::uint64_t>(std::floor(elapsed / pg));
  if (gyro_due > gyro_ticks_done_) {
    gyro_ticks_done_ = std::max(gyro_ticks_done_, gyro_due > kMaxCatchUpTicks ? gyro_due - kMaxCatchUpTicks : 0);
    std::uint64_t t = 0;
    while (gyro_ticks_done_ < gyro_due) {
      ++gyro_ticks_done_;
      ++gyro_tick_count_;
      t = grid_anchor_us_ + static_cast<std::uint64_t>(static_cast<double>(gyro_ticks_done_) * pg);
      mag_run_until(t);
      if ((regs_[0][kUserCtrl] & 0x20U) != 0) {
        i2c_master_tick(t);
      }
      if (t >= data_from) {
        regs_[0][kIntStatus1] |= 0x01U;
      }
    }
    if (t >= data_from) {
      sample_gyro(t);
    }
  }
  mag_run_until(now);

  const double pa = accel_period_us();
  const auto accel_due = static_cast<std::uint64_t>(std::floor(elapsed / pa));
  if (accel_due > accel_ticks_done_) {
    accel_ticks_done_ = accel_due;
    const std::uint64_t t = grid_anchor_us_ + static_cast<std::uint64_t>(static_cast<double>(accel_due) * pa);
    if (t >= data_from) {
      sample_accel(t);
    }
  }
}

// ------------------------------------------------------------------------------------ I2C master and AK09916 --

void Icm20948Emulator::i2c_master_tick(std::uint64_t t) noexcept {
  auto& b3 = regs_[3];
  const std::uint8_t ctrl0 = b3[kSlv0Ctrl];
  // I2C_SLV0_DELAY_EN: slave 0 only on every (1 + I2C_MST_DLY)-th sample.
  const unsigned every = (b3[kMstDelayCtrl] & 0x01U) != 0 ? 1U + (b3[kSlv4Ctrl] & 0x1FU) : 1U;
  const bool slave0_turn = (gyro_tick_count_ % every) == 0;
  if (slave0_turn && (ctrl0 & 0x80U) != 0 && (b3[kSlv0Addr] & 0x80U) != 0) {
    const unsigned len = ctrl0 & 0x0FU;
    if (!mag_present_ || (b3[kSlv0Addr] & 0x7FU) != kMagAddress) {
      regs_[0][kI2cMstStatus] |= 0x01U;
    } else {
      for (unsigned j = 0; j < len && kExtSens + j <= kExtSensLast; ++j) {
        regs_[0][kExtSens + j] = mag_read(static_cast<std::uint8_t>(b3[kSlv0Reg] + j));
      }
    }
  }
  if (slv4_pending_) {
    slv4_pending_ = false;
    b3[kSlv4Ctrl] &= 0x7FU;  // EN clears itself after the single transfer
    const bool is_read = (b3[kSlv4Addr] & 0x80U) != 0;
    if (!mag_present_ || (b3[kSlv4Addr] & 0x7FU) != kMagAddress) {
      regs_[0][kI2cMstStatus] |= 0x10U;
    } else {
      if (is_read) {
        b3[kSlv4Di] = mag_read(b3[kSlv4Reg]);
      } else {
        mag_write(b3[kSlv4Reg], b3[kSlv4Do], t);
      }
      regs_[0][kI2cMstStatus] |= 0x40U;
    }
  }
}

std::uint32_t Icm20948Emulator::mag_period_us() const noexcept {
  switch (mag_regs_[kMagCntl2] & 0x1FU) {
    case 0x02: return 100000;
    case 0x04: return 50000;
    case 0x06: return 20000;
    case 0x08: return 10000;
    default: return 0;
  }
}

void Icm20948Emulator::mag_run_until(std::uint64_t t) noexcept {
  const std::uint32_t period = mag_period_us();
  if (period == 0 || t < mag_mode_since_us_) {
    return;
  }
  const std::uint64_t due = (t - mag_mode_since_us_) / period;
  if (due > mag_measurements_ + 2) {
    mag_measurements_ = due - 2;  // only the newest measurements can still be in the registers
  }
  while (mag_measurements_ < due) {
    ++mag_measurements_;
    mag_measure(mag_mode_since_us_ + mag_measurements_ * period);
  }
}

void Icm20948Emulator::mag_measure(std::uint64_t t) noexcept {
  const MotionSample m = motion_.at(t);
  double sum_abs_ut = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    double b = m.field_ut[i] * kMagAxisSign[i];
    if (noise_.enabled) {
      b += noise_.mag_sigma_ut * gaussian();
    }
    sum_abs_ut += std::fabs(b);
    const double v = std::clamp(std::nearbyint(b / kMagUtPerLsb), -32752.0, 32752.0);
    const auto raw = static_cast<std::uint16_t>(static_cast<std::int16_t>(v));
    mag_regs_[kMagHxl + 2 * i] = static_cast<std::uint8_t>(raw & 0xFFU);
    mag_regs_[kMagHxl + 2 * i + 1] = static_cast<std::uint8_t>(raw >> 8U);
  }
  const bool overflow = forced_mag_overflow_ || sum_abs_ut >= kMagOverflow_ut;
  mag_regs_[kMagSt2] = overflow ? 0x08 : 0x00;
  if ((mag_regs_[kMagSt1] & 0x01U) != 0) {
    mag_regs_[kMagSt1] |= 0x02U;  // DOR: the previous sample was never read
  }
  mag_regs_[kMagSt1] |= 0x01U;
}

std::uint8_t Icm20948Emulator::mag_read(std::uint8_t reg) noexcept {
  const std::uint8_t v = peek_mag(reg);
  if (reg == kMagSt2) {
    mag_regs_[kMagSt1] = 0;  // reading ST2 ends the read cycle: DRDY and DOR clear
  }
  return v;
}

void Icm20948Emulator::mag_write(std::uint8_t reg, std::uint8_t value, std::uint64_t t) noexcept {
  if (reg == kMagCntl3 && (value & 0x01U) != 0) {
    const std::uint8_t wia1 = mag_regs_[kMagWia1];
    mag_regs_.fill(0);
    mag_regs_[kMagWia1] = wia1;
    mag_measurements_ = 0;
    return;
  }
  if (reg == kMagCntl2) {
    mag_regs_[kMagCntl2] = static_cast<std::uint8_t>(value & 0x1FU);
    mag_mode_since_us_ = t;
    mag_measurements_ = 0;
  }
}

// ------------------------------------------------------------------------------------------------ bus access --

hal::Result<void> Icm20948Emulator::read_registers(std::uint8_t reg, Span<std::uint8_t> out) noexcept {
  const std::uint64_t now = clock_.now_us();
  const auto length = static_cast<std::uint8_t>(std::min<std::size_t>(out.size(), 255));
  const bool resetting = in_reset(now);
  if ((resetting && reset_behaviour_ == ResetWindow::kNak) || nak_hit(reg, out.size(), false)) {
    log_.push_back({now, bank_, reg, 0, length, false, true});
    return make_unexpected(hal::Error::kNak);
  }
  advance(now);
  bool read_int_status1 = false;
  bool read_mst_status = false;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t a = reg + i;
    if (a > 0x7F) {
      out[i] = 0;
      continue;
    }
    const auto r = static_cast<std::uint8_t>(a);
    out[i] = peek(bank_, r);
    if (resetting && bank_ == 0 && r == kPwrMgmt1) {
      out[i] |= 0x80U;  // DEVICE_RESET reads back set until the reset is over
    }
    read_int_status1 = read_int_status1 || (bank_ == 0 && r == kIntStatus1);
    read_mst_status = read_mst_status || (bank_ == 0 && r == kI2cMstStatus);
  }
  if (read_int_status1) {
    regs_[0][kIntStatus1] = 0;
  }
  if (read_mst_status) {
    regs_[0][kI2cMstStatus] = 0;
  }
  log_.push_back({now, bank_, reg, out.empty() ? std::uint8_t{0} : out[0], length, false, false});
  return {};
}

hal::Result<void> Icm20948Emulator::write_register(std::uint8_t reg, std::uint8_t value) noexcept {
  const std::uint64_t now = clock_.now_us();
  const bool resetting = in_reset(now);
  if ((resetting && reset_behaviour_ == ResetWindow::kNak) || nak_hit(reg, 1, true) || reg > 0x7F) {
    log_.push_back({now, bank_, reg, value, 1, true, true});
    return make_unexpected(hal::Error::kNak);
  }
  log_.push_back({now, bank_, reg, value, 1, true, false});
  if (resetting) {
    return {};  // ResetWindow::kReadResetValue: the write is lost
  }
  advance(now);
  if (reg == kBankSel) {
    bank_ = static_cast<std::uint8_t>((value >> 4U) & 0x03U);
    return {};
  }
  auto& r = regs_[bank_];
  switch (bank_) {
    case 0:
      if (reg == kWhoAmI || reg == kI2cMstStatus || (reg >= kIntStatus && reg <= kIntStatus3) ||
          (reg >= kAccelOut && reg <= kExtSensLast)) {
        return {};  // read-only
      }
      if (reg == kPwrMgmt1) {
        if ((value & 0x80U) != 0) {
          load_defaults();
          reset_until_us_ = now + reset_window_us_;
          reset_pending_forever_ = reset_hangs_;
          return {};
        }
        const bool was_asleep = asleep();
        r[reg] = value;
        if (was_asleep && !asleep()) {
          awake_since_us_ = now;
          restart_grid(now);
        }
        return {};
      }
      r[reg] = value;
      return {};
    case 1:
      if ((reg >= kSelfTestGyro && reg < kSelfTestGyro + 3) || (reg >= kSelfTestAccel && reg < kSelfTestAccel + 3)) {
        return {};  // factory codes are OTP
      }
      r[reg] = value;
      return {};
    case 2:
      r[reg] = value;
      if (reg == kGyroDiv || reg == kAccelDiv1 || reg == kAccelDiv2 || reg == kGyroConfig1 || reg == kAccelConfig) {
        restart_grid(now);  // a new rate starts its sample grid at the write
      }
      return {};
    default:
      if (reg == kSlv4Di) {
        return {};
      }
      r[reg] = value;
      if (reg == kSlv4Ctrl && (value & 0x80U) != 0) {
        slv4_pending_ = true;
      }
      return {};
  }
}

}  // namespace legcal::hal::sim
