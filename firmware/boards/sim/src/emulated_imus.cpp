#include "legcal/firmware/boards/emulated_imus.hpp"

#include <algorithm>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "legcal/firmware/drivers/icm20948_registers.hpp"
#include "legcal/io/file.hpp"

namespace legcal::firmware::boards {
namespace {

constexpr std::array<char, 3> kLetters{'A', 'B', 'C'};

// A still chip without noise would repeat its output registers bit for bit, which the driver rightly reports as
// stuck data (a live ICM-20948 has several LSB of noise at any range). "none" therefore keeps a dither of about
// one LSB at the default ranges (16 g: 4.8 mm/s^2, 2000 dps: 1.1 mrad/s; AK09916: 0.15 uT).
constexpr double kDitherAcc_mps2 = 0.005;
constexpr double kDitherGyr_rad_s = 0.001;
constexpr double kDitherMag_ut = 0.15;

}  // namespace

void add_emulator_options(CLI::App& app, EmulatorOptions& o) {
  app.add_option("--type", o.motion_type,
                 "Motion of the simulated wearer: 0 = rich (every joint DOF excited), 1, 2 = the paper's types "
                 "(with an axis-isolation phase first)")
      ->check(CLI::IsMember({0, 1, 2}))
      ->capture_default_str();
  app.add_option("--seed", o.seed, "Seed of the body geometry, IMU mounting, motion and sensor errors")
      ->capture_default_str();
  app.add_option("--noise", o.noise,
                 "Sensor errors: mems (ICM-20948 white noise, bias and scale error) or none (exact motion plus "
                 "a 1-LSB dither, so that a still chip does not read as stuck)")
      ->check(CLI::IsMember({"none", "mems"}))
      ->capture_default_str();
  app.add_option("--truth", o.truth_path,
                 "Write the simulator's true lever arms and axes to this JSON file (legcal-lab simulate --truth format)");
  app.add_option("--nak-imu", o.nak_imu, "Make this IMU's chip NAK every register access (fault injection)")
      ->check(CLI::IsMember({"A", "B", "C"}));
  app.add_option("--nak-from", o.nak_from_s, "Hub time in seconds at which --nak-imu starts")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--nak-for", o.nak_for_s, "Seconds the chip keeps NAKing (0 = for good)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_flag(
      "--no-mag", [&o](std::int64_t) { o.mag_fitted = false; },
      "6-axis IMUs: the chips have no magnetometer and the hub fuses gyro and accelerometer only (6D)");
  app.add_option("--mag-disturbances", o.mag_disturbances,
                 "Magnetic-disturbance episodes per IMU (a field added to the chip's magnetometer, random direction)")
      ->check(CLI::Range(0, static_cast<int>(BodyMotion::kMaxMagEpisodes / 3)))
      ->capture_default_str();
  app.add_option("--mag-disturbance-s", o.mag_disturbance_s, "Length of each episode in seconds")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--mag-disturbance-ut", o.mag_disturbance_ut, "Disturbing field in uT (earth: about 45 uT)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--slip-on-signal", o.slip_on_signal,
                 "IMU:DURATION:MM[:DEG]: a strap slip (as --slip) that starts at the hub time SIGUSR1 arrives");
  app.add_option("--mag-disturbance-span", o.mag_disturbance_span_s,
                 "Episodes start uniformly within the first this many seconds of hub time minus their length "
                 "(default: the daemon's default window)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
}

BodyMotion::BodyMotion(const sim::SimConfig& config, bool sensor_errors) : config_(config), model_(config) {
  const sim::NoiseConfig n = sim::consumer_mems(config.rate_hz);
  // Its own stream of the seed, so the errors do not depend on how the simulator draws its numbers.
  std::mt19937_64 rng(config.seed ^ 0x5E11'50E5'0000'2094ULL);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (std::size_t s = 0; s < imus_.size(); ++s) {
    Imu& m = imus_[s];
    m.body = this;
    m.index = s;
    if (!sensor_errors) {
      continue;
    }
    for (Eigen::Index k = 0; k < 3; ++k) {
      m.acc_bias_mps2(k) = n.acc_bias_mps2 * normal(rng);
      m.gyr_bias_rad_s(k) = n.gyr_bias_rad_s * normal(rng);
      m.acc_scale(k) = 1.0 + n.acc_scale_err * normal(rng);
      m.gyr_scale(k) = 1.0 + n.gyr_scale_err * normal(rng);
    }
  }
}

void BodyMotion::add_slip(const sim::StrapSlip& slip) {
  config_.artefacts.slips.push_back(slip);
  model_ = sim::LowerBodyModel(config_);
  cached_t_us_ = UINT64_MAX;
}

void BodyMotion::set_mag_disturbances(const EmulatorOptions& options) {
  episodes_.clear();
  std::mt19937_64 rng(config_.seed ^ 0x3A6D'1571'0000'0017ULL);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double span_s = std::max(0.0, options.mag_disturbance_span_s - options.mag_disturbance_s);
  for (std::size_t s = 0; s < imus_.size(); ++s) {
    for (int k = 0; k < options.mag_disturbances && episodes_.size() < kMaxMagEpisodes; ++k) {
      MagEpisode e;
      e.imu = s;
      e.t0_s = uniform(rng) * span_s;
      e.t1_s = e.t0_s + options.mag_disturbance_s;
      Eigen::Vector3d dir(normal(rng), normal(rng), normal(rng));
      dir = dir.norm() > 0.0 ? Eigen::Vector3d(dir.normalized()) : Eigen::Vector3d::UnitX();
      e.field_G_ut = options.mag_disturbance_ut * dir;
      episodes_.push_back(e);
    }
  }
}

hal::sim::MotionSource BodyMotion::source(std::size_t imu) const noexcept {
  return {&BodyMotion::sample, &imus_.at(imu)};
}

const sim::BodyState& BodyMotion::state_at(std::uint64_t t_us) const {
  if (t_us != cached_t_us_) {
    cached_ = model_.evaluate(static_cast<double>(t_us) * 1e-6);
    cached_t_us_ = t_us;
  }
  return cached_;
}

hal::sim::MotionSample BodyMotion::sample(const void* context, std::uint64_t t_us) {
  const auto* m = static_cast<const Imu*>(context);
  const sim::ImuKinematics& k = m->body->state_at(t_us).imu[m->index];
  const Eigen::Vector3d f = k.specific_force_mps2().cwiseProduct(m->acc_scale) + m->acc_bias_mps2;
  const Eigen::Vector3d w = k.omega_rad_s.cwiseProduct(m->gyr_scale) + m->gyr_bias_rad_s;
  Eigen::Vector3d field_G = sim::kEarthField_ut;
  const double t_s = static_cast<double>(t_us) * 1e-6;
  for (const MagEpisode& e : m->body->episodes_) {
    if (e.imu == m->index && t_s >= e.t0_s && t_s < e.t1_s) {
      field_G += e.field_G_ut;
    }
  }
  const Eigen::Vector3d b = k.R_GS.transpose() * field_G;
  hal::sim::MotionSample out;
  for (Eigen::Index i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    out.specific_force_mps2[u] = f(i);
    out.angular_rate_rad_s[u] = w(i);
    out.field_ut[u] = b(i);
  }
  return out;
}

EmulatedImus::EmulatedImus(const EmulatorOptions& options, hal::Clock& clock, double duration_s) : options_(options) {
  sim::SimConfig c;
  c.motion_type = options.motion_type;
  c.seed = options.seed;
  c.duration_s = duration_s > 0.0 ? duration_s : 60.0;
  c.rate_hz = 100.0;
  const bool mems = options.noise == "mems";
  if (mems) {
    c.noise = sim::consumer_mems(c.rate_hz);
  }
  if (options.configure_body) {
    options.configure_body(&c);
  }
  body_ = std::make_unique<BodyMotion>(c, mems);
  body_->set_mag_disturbances(options);
  const sim::NoiseConfig n = sim::consumer_mems(c.rate_hz);
  for (std::size_t s = 0; s < chips_.size(); ++s) {
    chips_[s] = std::make_unique<Chip>(clock, clock, static_cast<std::uint8_t>(s));
    Chip& chip = *chips_[s];
    chip.emulator.set_motion(body_->source(s));
    hal::sim::Icm20948Emulator::Noise noise;
    noise.enabled = true;
    noise.acc_sigma_mps2 = mems ? n.acc_noise_mps2 : kDitherAcc_mps2;
    noise.gyr_sigma_rad_s = mems ? n.gyr_noise_rad_s : kDitherGyr_rad_s;
    noise.mag_sigma_ut = mems ? n.mag_noise_ut : kDitherMag_ut;
    noise.seed = options.seed * 0x9E37'79B9'7F4A'7C15ULL + s + 1;
    chip.emulator.set_noise(noise);
    chip.emulator.set_mag_present(options.mag_fitted);
  }
  if (!options.nak_imu.empty()) {
    nak_imu_ = options.nak_imu[0] - 'A';
  }
}

bool EmulatedImus::slip_now(std::uint64_t t_us) {
  if (options_.slip_on_signal.empty() || slipped_on_signal_) {
    return false;
  }
  char imu = 0;
  double dur = 0.0;
  double mm = 0.0;
  double deg = 0.0;
  const int n = std::sscanf(options_.slip_on_signal.c_str(), "%c:%lf:%lf:%lf", &imu, &dur, &mm, &deg);
  if ((n != 3 && n != 4) || imu < 'A' || imu > 'C') {
    return false;
  }
  sim::StrapSlip s;
  s.imu = imu - 'A';
  s.t0_s = static_cast<double>(t_us) * 1e-6;
  s.duration_s = dur;
  s.distance_m = mm * 1e-3;
  s.rotation_deg = n == 4 ? deg : 0.0;
  body_->add_slip(s);
  slipped_on_signal_ = true;
  return true;
}

std::array<firmware::sensing::Imu*, 3> EmulatedImus::imus() noexcept {
  return {&chips_[0]->driver, &chips_[1]->driver, &chips_[2]->driver};
}

void EmulatedImus::on_time(std::uint64_t t_us) noexcept {
  if (nak_imu_ < 0 || nak_done_) {
    return;
  }
  const double t_s = static_cast<double>(t_us) * 1e-6;
  hal::sim::Icm20948Emulator& emu = chips_[static_cast<std::size_t>(nak_imu_)]->emulator;
  if (!nak_active_ && t_s >= options_.nak_from_s) {
    // The bank select, the identity and the data-ready status cover every path of the driver (start and read):
    // after the first failure it no longer trusts its cached bank, so every access goes through REG_BANK_SEL.
    using hal::sim::Icm20948Emulator;
    emu.add_nak({Icm20948Emulator::kAnyBank, firmware::drivers::icm20948::kRegBankSel, Icm20948Emulator::Access::kBoth,
                 0, Icm20948Emulator::kForever});
    emu.add_nak({firmware::drivers::icm20948::kWhoAmI.bank, firmware::drivers::icm20948::kWhoAmI.address,
                 Icm20948Emulator::Access::kBoth, 0, Icm20948Emulator::kForever});
    emu.add_nak({firmware::drivers::icm20948::kIntStatus1.bank, firmware::drivers::icm20948::kIntStatus1.address,
                 Icm20948Emulator::Access::kBoth, 0, Icm20948Emulator::kForever});
    nak_active_ = true;
  }
  if (nak_active_ && options_.nak_for_s > 0.0 && t_s >= options_.nak_from_s + options_.nak_for_s) {
    emu.clear_naks();
    nak_active_ = false;
    nak_done_ = true;
  }
}

bool EmulatedImus::write_truth(const std::string& path, std::string* error) const {
  return io::write_text_file_atomic(path, sim::truth_to_json(body_->model().truth(), body_->config()).dump(2) + "\n",
                                    error);
}

std::string EmulatedImus::describe() const {
  const sim::Motion m = body_->config().resolved_motion();
  std::string s = "3 emulated ICM-20948 on SPI, motion " +
                  (sim::is_paper_type(m) ? "type " + std::to_string(options_.motion_type) : std::string(to_string(m))) +
                  " seed " + std::to_string(options_.seed) + ", noise " + options_.noise;
  const sim::ArtefactConfig& a = body_->config().artefacts;
  if (a.soft_tissue > 0.0 || a.wobble > 0.0 || a.impact > 0.0 || !a.slips.empty()) {
    s += ", artefacts (soft tissue " + std::to_string(a.soft_tissue) + ", wobble " + std::to_string(a.wobble) +
         ", impact " + std::to_string(a.impact) + ", " + std::to_string(a.slips.size()) + " slips)";
  }
  if (!options_.mag_fitted) {
    s += ", no magnetometers (6D)";
  }
  if (!body_->mag_episodes().empty()) {
    s += ", " + std::to_string(body_->mag_episodes().size()) + " magnetic-disturbance episodes";
  }
  if (nak_imu_ >= 0) {
    s += ", IMU " + options_.nak_imu + " NAKs from " + std::to_string(options_.nak_from_s) + " s";
  }
  return s;
}

void EmulatedImus::print_stats(const std::string& prefix) const {
  for (std::size_t s = 0; s < chips_.size(); ++s) {
    const firmware::drivers::Icm20948Stats& st = chips_[s]->driver.stats();
    std::fprintf(
        stderr, "%s: IMU %c driver: bus_errors %u stuck_events %u saturations %u mag_overflows %u mag_nacks %u\n",
        prefix.c_str(), kLetters[s], st.bus_errors, st.stuck_events, st.saturations, st.mag_overflows, st.mag_nacks);
  }
}

}  // namespace legcal::firmware::boards
