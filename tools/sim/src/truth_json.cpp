// The truth file of `legcal-lab simulate --truth` and of the hub simulator: every key of the paper-era format, then the
// real-body additions (motion, events, artefacts, sampling, orientation errors).
#include "legcal/sim/simulator.hpp"

namespace legcal::sim {
namespace {

nlohmann::json lever_set_json(const LeverArmSet& l) {
  return {{"l_mA", l.l_mA},
          {"l_mB", l.l_mB},
          {"l_nB", l.l_nB},
          {"l_nC", l.l_nC},
          {"l_nB_anatomical", l.l_nB_anatomical},
          {"l_nC_anatomical", l.l_nC_anatomical},
          {"hip_axis_B", l.hip_axis_B},
          {"knee_axis_B", l.knee_axis_B},
          {"knee_axis_C", l.knee_axis_C}};
}

std::string letter(int imu) {
  return std::string(1, io::kImuLetters[static_cast<std::size_t>(imu)]);
}

nlohmann::json body_json(const Truth& truth) {
  nlohmann::json j;
  j["l_mA"] = truth.l_mA;
  j["l_mB"] = truth.l_mB;
  j["l_nB"] = truth.l_nB;
  j["l_nC"] = truth.l_nC;
  j["l_nB_anatomical"] = truth.l_nB_anatomical;
  j["l_nC_anatomical"] = truth.l_nC_anatomical;
  j["hip_axis_B"] = truth.hip_axis_B;
  j["knee_axis_B"] = truth.knee_axis_B;
  j["knee_axis_C"] = truth.knee_axis_C;
  j["knee_hinge"] = truth.knee_hinge;
  j["hinge_shift_m"] = truth.hinge_shift_m;
  j["knee_convention"] = truth.knee_hinge ? "seel_closest_point" : "anatomical";
  j["thigh_length_m"] = truth.thigh_length_m;
  j["knee_axis_tilt_deg"] = truth.knee_axis_tilt_deg;
  j["hip_centre_pelvis_m"] = truth.hip_centre_pelvis_m;
  nlohmann::json imus = nlohmann::json::object();
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    imus[std::string(1, io::kImuLetters[s])] = {{"pos_segment_m", truth.imu_pos_segment_m[s]},
                                                {"mount_quat_wxyz", truth.mount_quat_wxyz[s]}};
  }
  j["imus"] = imus;
  j["main_motion_start_s"] = truth.main_motion_start_s;
  nlohmann::json iso = nlohmann::json::array();
  for (const IsolationWindow& w : truth.isolation) {
    iso.push_back({{"dof", w.dof}, {"t0_s", w.t0_s}, {"t1_s", w.t1_s}});
  }
  j["isolation"] = iso;
  // Real-body additions.
  j["lever_arm_definition"] =
      "nominal mounting in the neutral pose (all joint angles zero, no soft-tissue "
      "displacement, wobble or slip)";
  j["closest_point_shift_m"] = truth.closest_point_shift_m;
  j["knee_off_axis_fraction"] = truth.knee_off_axis_fraction;
  j["shank_length_m"] = truth.shank_length_m;
  j["motion"] = truth.motion;
  j["speed_mps"] = truth.speed_mps;
  j["stride_frequency_hz"] = truth.stride_frequency_hz;
  nlohmann::json hs = nlohmann::json::array();
  for (const HeelStrike& h : truth.heel_strikes) {
    hs.push_back(
        {{"t_s", h.t_s},
         {"leg", h.instrumented_leg ? "instrumented" : "other"},
         {"impact_peak_g", {{"A", h.impact_peak_g[0]}, {"B", h.impact_peak_g[1]}, {"C", h.impact_peak_g[2]}}}});
  }
  j["heel_strikes"] = hs;
  nlohmann::json slips = nlohmann::json::array();
  for (const SlipEvent& s : truth.slips) {
    slips.push_back({{"imu", letter(s.imu)},
                     {"t0_s", s.t0_s},
                     {"t1_s", s.t1_s},
                     {"distance_m", s.distance_m},
                     {"rotation_deg", s.rotation_deg},
                     {"before", lever_set_json(s.before)},
                     {"after", lever_set_json(s.after)}});
  }
  j["slips"] = slips;
  return j;
}

nlohmann::json config_json(const SimConfig& config) {
  const NoiseConfig& n = config.noise;
  nlohmann::json c;
  c["motion_type"] = config.motion_type;
  c["seed"] = config.seed;
  c["duration_s"] = config.duration_s;
  c["rate_hz"] = config.rate_hz;
  c["knee_hinge"] = config.knee_hinge;
  c["random_mounting"] = config.random_mounting;
  c["mount_in_plane_max_deg"] = config.mount_in_plane_max_deg;
  c["axis_isolation"] = config.axis_isolation.value_or(config.resolved_motion() == Motion::kType1 ||
                                                       config.resolved_motion() == Motion::kType2);
  c["with_orientation"] = config.with_orientation;
  c["with_mag"] = config.with_mag;
  c["forced_l_mA"] = config.l_mA ? nlohmann::json(*config.l_mA) : nlohmann::json(nullptr);
  c["forced_l_mB"] = config.l_mB ? nlohmann::json(*config.l_mB) : nlohmann::json(nullptr);
  c["noise"] = {{"gyr_noise_rad_s", n.gyr_noise_rad_s},
                {"acc_noise_mps2", n.acc_noise_mps2},
                {"gyr_bias_rad_s", n.gyr_bias_rad_s},
                {"acc_bias_mps2", n.acc_bias_mps2},
                {"gyr_scale_err", n.gyr_scale_err},
                {"acc_scale_err", n.acc_scale_err},
                {"acc_range_mps2", n.acc_range_mps2},
                {"gyr_range_rad_s", n.gyr_range_rad_s},
                {"mag_noise_ut", n.mag_noise_ut},
                {"ori_tilt_rw_deg_sqrt_s", n.ori_tilt_rw_deg_sqrt_s},
                {"ori_heading_offset_deg", n.ori_heading_offset_deg},
                {"ori_heading_uniform_deg", n.ori_heading_uniform_deg},
                {"ori_heading_drift_deg_s", n.ori_heading_drift_deg_s},
                {"mag_disturbance_episodes", n.mag_disturbance_episodes},
                {"mag_disturbance_duration_s", n.mag_disturbance_duration_s},
                {"mag_disturbance_ut", n.mag_disturbance_ut},
                {"mag_disturbance_heading_deg", n.mag_disturbance_heading_deg}};
  c["motion"] = to_string(config.resolved_motion());
  c["speed_mps"] = config.speed_mps ? nlohmann::json(*config.speed_mps) : nlohmann::json(nullptr);
  c["knee_off_axis_fraction"] = config.knee_off_axis_fraction;
  const ArtefactConfig& a = config.artefacts;
  nlohmann::json slips = nlohmann::json::array();
  for (const StrapSlip& s : a.slips) {
    slips.push_back({{"imu", letter(s.imu)},
                     {"t0_s", s.t0_s},
                     {"duration_s", s.duration_s},
                     {"distance_m", s.distance_m},
                     {"rotation_deg", s.rotation_deg}});
  }
  c["artefacts"] = {{"soft_tissue", a.soft_tissue}, {"wobble", a.wobble}, {"impact", a.impact}, {"slips", slips}};
  c["sampling"] = {{"offset_max_s", config.sampling.offset_max_s}, {"drift_max_ppm", config.sampling.drift_max_ppm}};
  return c;
}

}  // namespace

nlohmann::json truth_to_json(const Truth& truth, const SimConfig& config) {
  nlohmann::json j = body_json(truth);
  nlohmann::json md = nlohmann::json::array();
  for (const MagDisturbance& d : truth.mag_disturbances) {
    md.push_back({{"imu", letter(d.imu)},
                  {"t0_s", d.t0_s},
                  {"t1_s", d.t1_s},
                  {"field_G_ut", d.field_G_ut},
                  {"heading_peak_deg", d.heading_peak_deg}});
  }
  j["mag_disturbances"] = md;
  nlohmann::json rec = nlohmann::json::object();
  for (std::size_t s = 0; s < io::kImuCount; ++s) {
    const ImuRecordingTruth& r = truth.recording[s];
    rec[std::string(1, io::kImuLetters[s])] = {{"time_offset_s", r.time_offset_s},
                                               {"clock_drift_ppm", r.clock_drift_ppm},
                                               {"heading_offset_deg", r.heading_offset_deg},
                                               {"heading_drift_deg_s", r.heading_drift_deg_s},
                                               {"max_displacement_m", r.max_displacement_m},
                                               {"rms_displacement_m", r.rms_displacement_m},
                                               {"max_rotation_deg", r.max_rotation_deg},
                                               {"rms_rotation_deg", r.rms_rotation_deg},
                                               {"mean_displacement_segment_m", r.mean_displacement_segment_m},
                                               {"mean_rotation_segment_rad", r.mean_rotation_segment_rad}};
  }
  j["recording"] = rec;
  j["config"] = config_json(config);
  return j;
}

}  // namespace legcal::sim
