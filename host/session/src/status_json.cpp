#include "legcal/session/status_json.hpp"

#include <cmath>
#include <string>

#include "legcal/io/hex.hpp"
#include "legcal/io/recording.hpp"
#include "legcal/session/record.hpp"

namespace legcal::session {

using nlohmann::ordered_json;

namespace {

ordered_json vec3(const float* v) {
  return ordered_json::array({v[0], v[1], v[2]});
}

ordered_json nullable_vec3(const float* v) {
  ordered_json a = ordered_json::array();
  for (int i = 0; i < 3; ++i) {
    a.push_back(std::isfinite(v[i]) ? ordered_json(v[i]) : ordered_json(nullptr));
  }
  return a;
}

}  // namespace

ordered_json record_to_json(const proto::LeverArms& r) {
  ordered_json j;
  j["generation"] = r.generation;
  j["created_unix_s"] = r.created_unix_s;
  j["source"] = r.source == proto::LeverSource::kHost    ? "host"
                : r.source == proto::LeverSource::kOnHub ? "hub"
                                                         : "default";
  j["method"] = r.method <= static_cast<std::uint8_t>(calib::Method::kAuto)
                    ? calib::to_string(static_cast<calib::Method>(r.method))
                    : "unknown";
  j["status"] = r.status <= static_cast<std::uint8_t>(calib::CalibStatus::kOrientationContradictsGyro)
                    ? calib::to_string(static_cast<calib::CalibStatus>(r.status))
                    : "unknown";
  const char* names[] = {"l_mA", "l_mB", "l_nB", "l_nC"};
  ordered_json std_j;
  for (std::size_t i = 0; i < 4; ++i) {
    j[names[i]] = vec3(&r.lever_m[3 * i]);
    std_j[names[i]] = nullable_vec3(&r.std_m[3 * i]);
  }
  j["std"] = std_j;
  j["hip_axis_B"] = vec3(r.hip_axis_B.data());
  j["knee_axis_B"] = vec3(r.knee_axis_B.data());
  j["knee_axis_C"] = vec3(r.knee_axis_C.data());
  j["record_hex"] = record_hex(r);
  return j;
}

ordered_json device_info_to_json(const proto::DeviceInfo& d) {
  ordered_json j;
  j["serial"] = io::serial_text(d.serial);
  j["hw_version"] = std::to_string(d.hw_version >> 8U) + "." + std::to_string(d.hw_version & 0xFFU);
  j["fw_version"] = std::to_string(d.fw_major) + "." + std::to_string(d.fw_minor) + "." + std::to_string(d.fw_patch);
  j["protocol_version"] = d.protocol_version;
  ordered_json imus = ordered_json::array();
  for (std::size_t i = 0; i < proto::kImuCount; ++i) {
    imus.push_back({{"role", std::string(1, io::kImuLetters[i])},
                    {"chip", static_cast<int>(d.imu_chip[i])},
                    {"port", d.imu_port[i]},
                    {"mag", (d.imu_caps[i] & proto::kCapMag) != 0},
                    {"quat", (d.imu_caps[i] & proto::kCapQuat) != 0}});
  }
  j["imus"] = imus;
  j["sample_rate_hz"] = d.sample_rate_hz;
  j["acc_range_g"] = d.acc_range_g;
  j["gyr_range_dps"] = d.gyr_range_dps;
  j["can_node_id"] = d.can_node_id;
  return j;
}

ordered_json excitation_to_json(const ExcitationReport& x, double target) {
  ordered_json j;
  j["available"] = x.available;
  const auto joint = [](const JointExcitation& e) {
    return ordered_json{{"score", e.score},
                        {"sufficient", e.sufficient},
                        {"rms_rate_rad_s", e.rms_rate_rad_s},
                        {"axis_spread", e.axis_spread},
                        {"weakest", e.weakest},
                        {"hint", e.hint}};
  };
  j["hip"] = joint(x.hip);
  j["knee"] = joint(x.knee);
  j["knee_hinge"] = x.knee_hinge;
  j["knee_hinge_fraction"] = x.knee_hinge_fraction;
  j["target"] = target;
  return j;
}

ordered_json link_stats_to_json(const link::LinkStats& s) {
  return {{"packets_rx", s.packets_rx},     {"packets_tx", s.packets_tx}, {"units_rx", s.units_rx},
          {"units_tx", s.units_tx},         {"bad_units", s.bad_units},   {"bad_crc", s.bad_crc},
          {"lost_packets", s.lost_packets}, {"duplicates", s.duplicates}, {"late", s.late},
          {"kernel_drops", s.kernel_drops}};
}

ordered_json time_sync_to_json(const ClockSync& c) {
  return {{"valid", c.valid()},           {"offset_us", c.offset_us()}, {"drift_ppm", c.drift_ppm()},
          {"min_rtt_us", c.min_rtt_us()}, {"samples", c.samples()},     {"jumps", c.jumps()}};
}

}  // namespace legcal::session
