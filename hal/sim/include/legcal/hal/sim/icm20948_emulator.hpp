// Register-level emulator of a TDK ICM-20948 with its AK09916 magnetometer (DS-000189 rev 1.3), in the manner of
// Zephyr's emul_bmi160: the real driver talks to it through hal::ImuBus and cannot tell the difference, as far as
// the behaviour modelled here goes:
//   - four user banks behind REG_BANK_SEL with reset defaults; WHO_AM_I 0xEA; bank-1 SELF_TEST codes
//   - DEVICE_RESET: registers back to defaults, then a reset window in which accesses NAK (or read reset values
//     and drop writes), so a driver that does not wait fails; the chip comes out asleep (PWR_MGMT_1 = 0x41)
//   - SLEEP freezes the outputs; data starts 35 ms (gyro start-up) after waking
//   - sample ticks at 1.1 kHz / (1 + GYRO_SMPLRT_DIV), accel at 1.125 kHz / (1 + ACCEL_SMPLRT_DIV) (9 / 4.5 kHz
//     with FCHOICE = 0); INT_STATUS_1.RAW_DATA_0_RDY set at each gyro tick, cleared when read
//   - 16-bit two's complement outputs scaled by FS_SEL, clamped at full scale; temperature 333.87 LSB/degC + 21
//   - the I2C master (USER_CTRL.I2C_MST_EN): slave 0 reads into EXT_SLV_SENS_DATA_xx and slave 4 single transfers
//     at each tick, NACK bits in I2C_MST_STATUS (cleared on read)
//   - the AK09916: WIA 0x48 0x09, CNTL2 modes (10/20/50/100 Hz continuous), CNTL3 soft reset, ST1.DRDY/DOR,
//     ST2.HOFL (|X|+|Y|+|Z| >= 4912 uT), 0.15 uT/LSB little endian, its axes X, -Y, -Z of the chip's
//   - self-test: the CTEN / ST_EN bits add the factory response (decoded from the codes, 2620 * 1.01^(code-1)
//     LSB at FS 0) times a per-axis scale the test chooses (1 = healthy)
// Not modelled: the DLPF (outputs are the motion sampled at the tick), FIFO, DMP, low-power/cycle modes, offsets.
//
// Host only (std::vector for the access log). Not thread-safe; time comes from the clock given at construction.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "legcal/hal/clock.hpp"
#include "legcal/hal/imu_bus.hpp"
#include "legcal/hal/sim/motion_source.hpp"

namespace legcal::hal::sim {

class Icm20948Emulator final : public hal::ImuBus {
 public:
  static constexpr std::uint8_t kAnyBank = 0xFF;
  static constexpr std::uint32_t kForever = UINT32_MAX;

  enum class Access : std::uint8_t { kRead = 1, kWrite = 2, kBoth = 3 };

  /// NAK accesses to one register: the first `after` matching accesses succeed, the next `count` NAK. A burst
  /// read NAKs when any register it covers matches. bank kAnyBank matches every bank (e.g. REG_BANK_SEL).
  struct NakRule {
    std::uint8_t bank = kAnyBank;
    std::uint8_t reg = 0;
    Access access = Access::kBoth;
    std::uint32_t after = 0;
    std::uint32_t count = kForever;
  };

  /// Deterministic Gaussian noise added before quantisation, per sample and axis.
  struct Noise {
    bool enabled = true;
    double acc_sigma_mps2 = 0.02;
    double gyr_sigma_rad_s = 0.002;
    double mag_sigma_ut = 0.3;
    std::uint64_t seed = 0x20948;
  };

  /// Factory codes in bank 1 and the response the part really has, relative to what the codes promise.
  struct SelfTestModel {
    std::array<std::uint8_t, 3> gyr_codes{40, 45, 50};
    std::array<std::uint8_t, 3> acc_codes{60, 65, 70};
    std::array<double, 3> gyr_scale{1.0, 1.0, 1.0};
    std::array<double, 3> acc_scale{1.0, 1.0, 1.0};
  };

  enum class ResetWindow : std::uint8_t {
    kNak,             ///< every access NAKs until the reset is over
    kReadResetValue,  ///< reads return reset values (PWR_MGMT_1 still shows DEVICE_RESET), writes are dropped
  };

  struct LogEntry {
    std::uint64_t t_us;
    std::uint8_t bank;
    std::uint8_t reg;
    std::uint8_t value;   ///< written value, or the first byte read
    std::uint8_t length;  ///< 1 for writes
    bool write;
    bool nak;
  };

  /// clock is borrowed; it should be the VirtualClock the driver under test delays on.
  explicit Icm20948Emulator(const hal::Clock& clock, MotionSource motion = {}) noexcept;

  [[nodiscard]] hal::Result<void> read_registers(std::uint8_t reg, Span<std::uint8_t> out) noexcept override;
  [[nodiscard]] hal::Result<void> write_register(std::uint8_t reg, std::uint8_t value) noexcept override;

  // ---- set-up ----
  void set_motion(MotionSource motion) noexcept { motion_ = motion; }
  void set_noise(const Noise& noise) noexcept;
  void set_self_test(const SelfTestModel& model) noexcept;
  /// Length of the reset window (default 100 ms: the datasheet's maximum, so only a driver that waits it passes).
  void set_reset_window(std::uint32_t duration_us, ResetWindow behaviour = ResetWindow::kNak) noexcept;

  // ---- fault injection ----
  void add_nak(const NakRule& rule) { naks_.push_back({rule, 0}); }
  void clear_naks() noexcept { naks_.clear(); }
  void set_who_am_i(std::uint8_t value) noexcept;                      ///< survives resets, like a different part would
  void set_reset_hangs(bool hangs) noexcept { reset_hangs_ = hangs; }  ///< the next reset never ends
  void set_stuck(bool stuck) noexcept { stuck_ = stuck; }              ///< outputs frozen, data-ready keeps coming
  /// bit i: accel axis i, bit 3 + i: gyro axis i read +full scale (0x7FFF) whatever the motion.
  void force_saturation(std::uint8_t axes) noexcept { forced_saturation_ = axes; }
  void set_mag_present(bool present) noexcept { mag_present_ = present; }  ///< absent: aux-bus NACKs
  void set_mag_id(std::uint8_t wia2) noexcept { mag_wia2_ = wia2; }
  void force_mag_overflow(bool overflow) noexcept { forced_mag_overflow_ = overflow; }

  // ---- inspection (no side effects) ----
  [[nodiscard]] const std::vector<LogEntry>& log() const noexcept { return log_; }
  void clear_log() noexcept { log_.clear(); }
  [[nodiscard]] std::uint8_t peek(std::uint8_t bank, std::uint8_t reg) const noexcept;
  [[nodiscard]] std::uint8_t peek_mag(std::uint8_t reg) const noexcept;
  [[nodiscard]] std::uint8_t current_bank() const noexcept { return bank_; }
  [[nodiscard]] bool asleep() const noexcept;
  [[nodiscard]] std::uint32_t gyro_ticks() const noexcept { return gyro_tick_count_; }

  /// Factory self-test response in LSB at FS 0 for a code (0 for code 0), as the emulator decodes it.
  [[nodiscard]] static double factory_response_lsb(std::uint8_t code) noexcept;

 private:
  struct ActiveNak {
    NakRule rule;
    std::uint32_t seen;
  };

  [[nodiscard]] bool in_reset(std::uint64_t now) const noexcept;
  [[nodiscard]] bool nak_hit(std::uint8_t reg, std::size_t length, bool write) noexcept;
  void load_defaults() noexcept;
  void advance(std::uint64_t now) noexcept;
  void restart_grid(std::uint64_t now) noexcept;
  [[nodiscard]] double gyro_period_us() const noexcept;
  [[nodiscard]] double accel_period_us() const noexcept;
  void sample_gyro(std::uint64_t t) noexcept;
  void sample_accel(std::uint64_t t) noexcept;
  void i2c_master_tick(std::uint64_t t) noexcept;
  void mag_run_until(std::uint64_t t) noexcept;
  void mag_measure(std::uint64_t t) noexcept;
  [[nodiscard]] std::uint8_t mag_read(std::uint8_t reg) noexcept;
  void mag_write(std::uint8_t reg, std::uint8_t value, std::uint64_t t) noexcept;
  [[nodiscard]] std::uint32_t mag_period_us() const noexcept;
  [[nodiscard]] double gaussian() noexcept;
  void put16(std::uint8_t reg, double value_lsb, bool force_full_scale) noexcept;

  const hal::Clock& clock_;
  MotionSource motion_;
  Noise noise_{};
  SelfTestModel self_test_{};
  std::uint32_t reset_window_us_ = 100000;
  ResetWindow reset_behaviour_ = ResetWindow::kNak;
  std::vector<ActiveNak> naks_;
  std::vector<LogEntry> log_;

  std::array<std::array<std::uint8_t, 128>, 4> regs_{};
  std::uint8_t bank_ = 0;
  std::uint8_t who_am_i_ = 0xEA;
  std::uint64_t reset_until_us_ = 0;
  bool reset_pending_forever_ = false;
  bool reset_hangs_ = false;
  bool stuck_ = false;
  std::uint8_t forced_saturation_ = 0;

  std::uint64_t awake_since_us_ = 0;
  std::uint64_t grid_anchor_us_ = 0;
  std::uint64_t gyro_ticks_done_ = 0;
  std::uint64_t accel_ticks_done_ = 0;
  std::uint32_t gyro_tick_count_ = 0;
  bool slv4_pending_ = false;

  std::array<std::uint8_t, 0x40> mag_regs_{};
  bool mag_present_ = true;
  std::uint8_t mag_wia2_ = 0x09;
  bool forced_mag_overflow_ = false;
  std::uint64_t mag_mode_since_us_ = 0;
  std::uint64_t mag_measurements_ = 0;

  std::uint64_t rng_state_ = 0;
  bool have_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace legcal::hal::sim
