#include "legcal/eval/knee_family.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "legcal/host/calibration.hpp"
#include "legcal/sim/presets.hpp"
#include "legcal/sim/simulator.hpp"
#include "pool.hpp"

namespace legcal::eval {
namespace {

using Json = nlohmann::ordered_json;
using Vec3d = Eigen::Vector3d;

Vec3d vec(const std::array<double, 3>& a) {
  return {a[0], a[1], a[2]};
}

struct Member {
  double knee_3d_m = 0.0;     ///< rms of the two knee vectors' errors against the anatomical centre
  double knee_along_m = 0.0;  ///< the along-axis part of that error (rms)
  double knee_perp_m = 0.0;   ///< the part perpendicular to the axis (rms)
  double hip_m = 0.0;
  double weight = 0.0;
  double sigma_m = 0.0;
  std::string along_axis;
  std::string status;
};

sim::SimConfig member_config(bool realistic, std::uint64_t seed, double fraction, double duration_s) {
  sim::SimConfig c;
  c.seed = seed;
  c.duration_s = duration_s;
  if (realistic) {
    c.motion = sim::Motion::kWalk;
    sim::apply_realistic(&c);
  } else {
    c.motion_type = 1;
  }
  c.knee_off_axis_fraction = fraction;  // after the preset, which draws its own
  return c;
}

Member run_member(bool realistic, std::uint64_t seed, double fraction, double duration_s) {
  const sim::SimOutput out = sim::simulate(member_config(realistic, seed, fraction, duration_s));
  const auto r = host::run_pipeline<double>(out.rec, host::PipelineOptions<double>());
  Member m;
  if (!r) {
    m.status = "error: " + r.error();
    m.knee_3d_m = m.knee_along_m = m.knee_perp_m = m.hip_m = std::nan("");
    return m;
  }
  const calib::CalibResult<double>& c = r->result;
  const sim::Truth& t = out.truth;
  const Vec3d ab = vec(t.knee_axis_B).normalized();
  const Vec3d ac = vec(t.knee_axis_C).normalized();
  const Vec3d eb = c.lever.l_nb_m - vec(t.l_nB_anatomical);
  const Vec3d ec = c.lever.l_nc_m - vec(t.l_nC_anatomical);
  const double along_b = eb.dot(ab);
  const double along_c = ec.dot(ac);
  m.knee_3d_m = std::sqrt(0.5 * (eb.squaredNorm() + ec.squaredNorm()));
  m.knee_along_m = std::sqrt(0.5 * (along_b * along_b + along_c * along_c));
  m.knee_perp_m = std::sqrt(0.5 * ((eb - along_b * ab).squaredNorm() + (ec - along_c * ac).squaredNorm()));
  m.hip_m =
      std::sqrt(0.5 * ((c.lever.l_ma_m - vec(t.l_mA)).squaredNorm() + (c.lever.l_mb_m - vec(t.l_mB)).squaredNorm()));
  m.weight = c.knee_along_axis_weight;
  m.sigma_m = c.knee_along_axis_sigma_m;
  m.along_axis = calib::to_string(c.knee_along_axis);
  m.status = calib::to_string(c.status);
  return m;
}

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) {
    return std::nan("");
  }
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

Json finite_or_null(double x) {
  return std::isfinite(x) ? Json(x) : Json(nullptr);
}

}  // namespace

Json run_knee_family(const KneeFamilyOptions& options) {
  std::vector<double> fractions = options.fractions;
  if (fractions.empty()) {
    for (int k = 0; k <= 20; ++k) {
      fractions.push_back(0.01 * k);
    }
  }
  const std::size_t nf = fractions.size();
  const auto nb = static_cast<std::size_t>(std::max(1, options.bodies));
  const std::array<bool, 2> conditions = {false, true};
  std::vector<Member> members(conditions.size() * nb * nf);
  detail::run_pool(members.size(), options.threads, [&](std::size_t i) {
    const std::size_t ci = i / (nb * nf);
    const std::size_t bi = (i / nf) % nb;
    const std::size_t fi = i % nf;
    members[i] = run_member(conditions[ci], options.seed + bi, fractions[fi], options.duration_s);
  });
  Json out;
  out["fractions"] = fractions;
  out["bodies"] = nb;
  out["seed"] = options.seed;
  out["duration_s"] = options.duration_s;
  for (std::size_t ci = 0; ci < conditions.size(); ++ci) {
    Json cond;
    Json rows = Json::array();
    double worst_jump = 0.0;
    for (std::size_t fi = 0; fi < nf; ++fi) {
      std::vector<double> e3, ea, ep, w, eh;
      Json per_body = Json::array();
      for (std::size_t bi = 0; bi < nb; ++bi) {
        const Member& m = members[(ci * nb + bi) * nf + fi];
        e3.push_back(m.knee_3d_m);
        ea.push_back(m.knee_along_m);
        ep.push_back(m.knee_perp_m);
        w.push_back(m.weight);
        eh.push_back(m.hip_m);
        per_body.push_back({{"seed", options.seed + bi},
                            {"knee_3d_m", finite_or_null(m.knee_3d_m)},
                            {"knee_along_m", finite_or_null(m.knee_along_m)},
                            {"knee_perp_m", finite_or_null(m.knee_perp_m)},
                            {"hip_m", finite_or_null(m.hip_m)},
                            {"along_axis", m.along_axis},
                            {"data_weight", m.weight},
                            {"along_axis_sigma_m", finite_or_null(m.sigma_m)},
                            {"status", m.status}});
        if (fi > 0) {
          const Member& prev = members[(ci * nb + bi) * nf + fi - 1];
          worst_jump = std::max(worst_jump, std::abs(m.knee_3d_m - prev.knee_3d_m));
        }
      }
      rows.push_back({{"fraction", fractions[fi]},
                      {"knee_3d_median_m", finite_or_null(median(e3))},
                      {"knee_along_median_m", finite_or_null(median(ea))},
                      {"knee_perp_median_m", finite_or_null(median(ep))},
                      {"hip_median_m", finite_or_null(median(eh))},
                      {"data_weight_median", finite_or_null(median(w))},
                      {"members", per_body}});
    }
    cond["rows"] = rows;
    cond["max_jump_m"] = worst_jump;  // largest change of one body's knee error between neighbouring fractions
    out[conditions[ci] ? "realistic" : "clean"] = cond;
  }
  return out;
}

std::string knee_family_markdown(const Json& family) {
  std::string s = "# Knee family: the knee 0-20 % off its hinge\n\n";
  char buf[256];
  for (const char* name : {"clean", "realistic"}) {
    if (!family.contains(name)) {
      continue;
    }
    const Json& c = family[name];
    std::snprintf(buf, sizeof buf,
                  "## %s\n\nKnee vectors against the anatomical centre (rms of l_nB, l_nC; median over %d bodies), "
                  "default pipeline. Largest jump of one body's error between neighbouring fractions: %.2f mm.\n\n",
                  name, family["bodies"].get<int>(), 1e3 * c["max_jump_m"].get<double>());
    s += buf;
    s += "| off-axis | knee 3-D mm | along axis mm | perpendicular mm | hip mm | data weight "
         "|\n|---|---|---|---|---|---|\n";
    for (const Json& r : c["rows"]) {
      auto mm = [](const Json& x) { return x.is_null() ? std::nan("") : 1e3 * x.get<double>(); };
      std::snprintf(buf, sizeof buf, "| %.3f | %.1f | %.1f | %.1f | %.1f | %.2f |\n", r["fraction"].get<double>(),
                    mm(r["knee_3d_median_m"]), mm(r["knee_along_median_m"]), mm(r["knee_perp_median_m"]),
                    mm(r["hip_median_m"]),
                    r["data_weight_median"].is_null() ? std::nan("") : r["data_weight_median"].get<double>());
      s += buf;
    }
    s += "\n";
  }
  return s;
}

}  // namespace legcal::eval
