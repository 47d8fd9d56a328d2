// The error norm used in every result:
//   e(y, r) = max_i |y_i - r_i| / (1 + |r_i|)
// a mixed absolute/relative max norm with unit scale: absolute for components near zero,
// relative for large ones. Stated as "mixed-max" in the outputs.
#pragma once

#include "odestudy/problems/problem.hpp"

namespace odestudy {

inline constexpr const char* kErrorNormName = "mixed-max: max_i |y_i - r_i| / (1 + |r_i|)";

inline double mixed_error(CRef y, CRef ref) {
  return ((y - ref).array().abs() / (1.0 + ref.array().abs())).maxCoeff();
}

}  // namespace odestudy
