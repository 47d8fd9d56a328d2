// Test `softbody`: the largest stable step of the explicit and symplectic methods on the
// default soft body (problems/softbody/softbody.hpp), bisected on real runs, beside the
// prediction from the fastest mode (Spectra), at moduli E of 0.3 .. 3 times the default
// (undamped), at a coarser and a finer mesh (default E, undamped) and with the default
// dampers; and the exponents of dt_max in E (theory -1/2: k_e = E V_e / l0^2, so omega_max ~
// sqrt(E / (density l0^2))) and in the spacing (theory +1 for a uniformly refined mesh; the
// jittered meshes differ in their worst tets, so the fit of the predictions is the reference).
// The measurement is step_limit_rows (step_limit.cpp), shared with the cloth.
#include <fmt/format.h>

#include "odestudy/analysis/stability/support.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy::stability {

namespace {

struct SoftBodyPoint {
  double modulus_factor = 1.0;  // times the default E
  double spacing = 0.35;        // of the mesher, in the mesh's units
  double kd = 0.0;
};

StepLimitStudy softbody_study(const StabilityOptions& o) {
  StepLimitStudy study;
  study.test = StabilityTest::softbody;
  study.problem = "softbody";
  study.reported = {"E", "spacing", "kd"};
  study.options.t_end = o.quick ? 0.25 : 1.0;
  enum Fit : std::size_t { in_modulus, in_spacing };
  study.fits = {
      {"exponent of dt_max in E", "E",
       "least-squares slope of log dt_max vs log E (spacing 0.35, kd = 0); theory: the same "
       "fit of the predictions (-1/2)"},
      {"exponent of dt_max in spacing", "spacing",
       "slope of log dt_max vs log spacing (default E, kd = 0); theory: the same fit of the "
       "predictions (about +1)"},
  };
  const ProblemEntry* entry = find_problem(study.problem);
  if (entry == nullptr) return study;
  const Parameters defaults(entry->parameters);
  std::vector<SoftBodyPoint> points;
  for (double f :
       o.quick ? std::vector<double>{0.3, 1.0, 3.0} : std::vector<double>{0.1, 0.3, 1.0, 3.0})
    points.push_back({f, 0.35, 0.0});
  for (double s : o.quick ? std::vector<double>{0.5} : std::vector<double>{0.5, 0.25})
    points.push_back({1.0, s, 0.0});
  points.push_back({1.0, 0.35, defaults.real("kd")});
  for (const SoftBodyPoint& c : points) {
    StepLimitPoint point{{fmt::format("E={}", c.modulus_factor * defaults.real("E")),
                          fmt::format("spacing={}", c.spacing), fmt::format("kd={}", c.kd)},
                         {}};
    if (c.kd == 0.0) {
      if (c.spacing == 0.35) point.fits.push_back(in_modulus);
      if (c.modulus_factor == 1.0) point.fits.push_back(in_spacing);
    }
    study.points.push_back(std::move(point));
  }
  return study;
}

}  // namespace

std::vector<StabilityRow> softbody_rows(const IntegratorEntry& method, const StabilityOptions& o) {
  return step_limit_rows(softbody_study(o), method, o);
}

}  // namespace odestudy::stability
