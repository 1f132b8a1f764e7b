#include "legcal/sim/sim_cli.hpp"

#include <cstdio>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "legcal/io/csv.hpp"
#include "legcal/io/file.hpp"
#include "legcal/sim/simulator.hpp"

namespace legcal::sim {
namespace {

struct SimulateOptions {
  int motion_type = 1;
  std::uint64_t seed = 1;
  double duration_s = 60.0;
  double rate_hz = 100.0;
  std::string noise = "none";
  bool no_orientation = false;
  bool no_mag = false;
  bool aligned = false;
  bool three_dof_knee = false;
  std::string isolation = "auto";
  int mag_episodes = 0;
  double mag_episode_s = 5.0;
  double mag_field_ut = 30.0;
  double mag_heading_deg = 5.0;
  std::vector<double> l_mA, l_mB;
  std::string out_csv, out_truth;
};

void run_simulate(const SimulateOptions& o) {
  SimConfig c;
  c.motion_type = o.motion_type;
  c.seed = o.seed;
  c.duration_s = o.duration_s;
  c.rate_hz = o.rate_hz;
  c.knee_hinge = !o.three_dof_knee;
  c.random_mounting = !o.aligned;
  if (o.isolation != "auto") c.axis_isolation = o.isolation == "on";
  if (o.noise == "mems") c.noise = consumer_mems(o.rate_hz);
  c.noise.mag_disturbance_episodes = o.mag_episodes;
  c.noise.mag_disturbance_duration_s = o.mag_episode_s;
  c.noise.mag_disturbance_ut = o.mag_field_ut;
  c.noise.mag_disturbance_heading_deg = o.mag_heading_deg;
  c.with_orientation = !o.no_orientation;
  c.with_mag = !o.no_mag;
  if (!o.l_mA.empty()) c.l_mA = std::array<double, 3>{o.l_mA[0], o.l_mA[1], o.l_mA[2]};
  if (!o.l_mB.empty()) c.l_mB = std::array<double, 3>{o.l_mB[0], o.l_mB[1], o.l_mB[2]};

  SimOutput sim;
  try {
    sim = simulate(c);
  } catch (const std::invalid_argument& e) {
    throw CLI::ValidationError("simulate", e.what());
  }
  std::string error;
  if (!io::write_csv_file(sim.rec, o.out_csv, &error)) throw CLI::RuntimeError("simulate: " + error, 2);
  if (!io::write_text_file_atomic(o.out_truth, truth_to_json(sim.truth, c).dump(2) + "\n", &error)) {
    throw CLI::RuntimeError("simulate: " + error, 2);
  }
  const Table1 t = table1_statistic(sim.rec);
  std::cout << "wrote " << sim.rec.size() << " samples to " << o.out_csv << ", truth to " << o.out_truth << "\n"
            << "Table 1 statistic (mean squared difference of gyro axes 12, 13, 23; rad^2/s^2):\n";
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    std::cout << "  " << io::kImuLetters[s] << ": " << t[s][0] << ", " << t[s][1] << ", " << t[s][2] << "\n";
  }
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto opts = std::make_shared<SimulateOptions>();
  CLI::App* sub = app.add_subcommand("simulate", "Simulate pelvis/thigh/shank IMU data with known lever arms");
  sub->add_option("--type", opts->motion_type,
                  "Motion: 0 = rich (every DOF strongly excited), 1 = paper type 1 (low variation, hinge knee), "
                  "2 = paper type 2 (high variation, 3-DOF hip and knee)")
      ->check(CLI::IsMember({0, 1, 2}))
      ->capture_default_str();
  sub->add_option("--seed", opts->seed, "Seed of geometry, mounting, motion and noise; same seed, same bytes")
      ->capture_default_str();
  sub->add_option("--duration", opts->duration_s, "Length in seconds, isolation phase included")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--rate", opts->rate_hz, "Sample rate in Hz")->check(CLI::PositiveNumber)->capture_default_str();
  sub->add_option("--noise", opts->noise,
                  "Sensor errors: none, or mems (ICM-20948-like noise, bias, scale, range; "
                  "1 deg/min tilt drift and 2 deg heading offset on the orientation)")
      ->check(CLI::IsMember({"none", "mems"}))
      ->capture_default_str();
  sub->add_option("--isolation", opts->isolation,
                  "Axis-isolation phase (each joint DOF alone) at the start: auto = on for types 1 and 2")
      ->check(CLI::IsMember({"auto", "on", "off"}))
      ->capture_default_str();
  sub->add_option("--mag-disturbances", opts->mag_episodes,
                  "Magnetic-disturbance episodes per IMU (field added to the magnetometer, heading error pulled "
                  "into the orientation output)")
      ->check(CLI::Range(0, 100))
      ->capture_default_str();
  sub->add_option("--mag-disturbance-s", opts->mag_episode_s, "Length of each episode in seconds")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  sub->add_option("--mag-disturbance-ut", opts->mag_field_ut, "Disturbing field in uT (earth: 45 uT)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--mag-disturbance-heading", opts->mag_heading_deg,
                  "Heading error in degrees a 9D filter picks up by the end of an episode (decays after)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--no-orientation", opts->no_orientation, "Omit the orientation quaternion columns");
  sub->add_flag("--no-mag", opts->no_mag, "Omit the magnetometer columns");
  sub->add_flag("--aligned-mounting", opts->aligned, "IMU axes equal to the segment axes (no random mounting)");
  sub->add_flag("--3dof-knee", opts->three_dof_knee, "3-DOF knee for types 0 and 1 (type 2 always has one)");
  sub->add_option("--l-mA", opts->l_mA, "Force the true hip-to-A lever arm X Y Z in metres (A frame)")->expected(3);
  sub->add_option("--l-mB", opts->l_mB, "Force the true hip-to-B lever arm X Y Z in metres (B frame)")->expected(3);
  sub->add_option("--out", opts->out_csv, "Recording CSV to write")->required();
  sub->add_option("--truth", opts->out_truth, "Truth JSON to write (lever arms, axes, configuration)")->required();
  sub->callback([opts]() { run_simulate(*opts); });
}

}  // namespace legcal::sim
