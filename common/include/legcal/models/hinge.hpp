// The knee hinge's unobservable direction (math.md): for a 1-DOF knee, shifting the knee centre along the axis,
// l_nB += s r_nB and l_nC += s r_nC, changes no residual of any model. legcal's one convention, applied to every
// method: Seel's closest point (eqs. 11-12), the point on the axis midway between the two IMUs' projections,
// i.e. r_nB . l_nB + r_nC . l_nC = 0.
#pragma once

#include "legcal/types.hpp"

namespace legcal::models {

template <typename S>
struct HingeCorrection {
  Vec3<S> l_nb_m;
  Vec3<S> l_nc_m;
  S shift_m;  ///< the s that was removed: how far along the axis the input sat from the convention's point
};

/// Requires unit axes r_nb (in B) and r_nc (in C) describing the same physical axis with consistent sign.
template <typename S>
[[nodiscard]] HingeCorrection<S> hinge_closest_point(const Vec3<S>& l_nb_m, const Vec3<S>& l_nc_m, const Vec3<S>& r_nb,
                                                     const Vec3<S>& r_nc) noexcept {
  const S s = S(0.5) * (r_nb.dot(l_nb_m) + r_nc.dot(l_nc_m));
  return {l_nb_m - s * r_nb, l_nc_m - s * r_nc, s};
}

/// The stacked 12-vector direction of the along-axis shift (unit norm), in LeverArms order.
template <typename S>
[[nodiscard]] VecN<S, 12> hinge_null_direction(const Vec3<S>& r_nb, const Vec3<S>& r_nc) noexcept {
  VecN<S, 12> v = VecN<S, 12>::Zero();
  v.template segment<3>(6) = r_nb;
  v.template segment<3>(9) = r_nc;
  return v / v.norm();
}

}  // namespace legcal::models
