// Test `cloth`: the largest stable step of the explicit and symplectic methods on the default
// cloth, bisected on real runs, beside the prediction from the fastest mode (Spectra), at
// stiffnesses 0.1 .. 3 times the default (n = 10, undamped), at n = 6 and 14 (default ks,
// undamped) and with the default dampers; and the exponents of dt_max in ks (theory -1/2:
// omega_max ~ sqrt(ks / m)) and in n. The points are the cloth's; the measurement is
// step_limit_rows (step_limit.cpp), which another network problem shares with its own points.
#include <fmt/format.h>

#include "odestudy/analysis/stability/support.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy::stability {

namespace {

// One point of the cloth's step-limit sweep.
struct ClothPoint {
  double stiffness_factor = 1.0;  // times the default ks_structural, ks_shear, ks_bend
  long n = 10;
  double kd = 0.0;
};

std::vector<std::string> cloth_assignments(const ClothPoint& c) {
  const Parameters defaults(find_problem("cloth")->parameters);
  std::vector<std::string> a = {fmt::format("n={}", c.n), fmt::format("kd={}", c.kd)};
  for (const char* name : {"ks_structural", "ks_shear", "ks_bend"})
    a.push_back(fmt::format("{}={}", name, c.stiffness_factor * defaults.real(name)));
  return a;
}

StepLimitStudy cloth_study(const StabilityOptions& o) {
  StepLimitStudy study;
  study.test = StabilityTest::cloth;
  study.problem = "cloth";
  study.reported = {"ks_structural", "n", "kd"};
  study.options.t_end = o.quick ? 0.25 : 1.0;
  enum Fit : std::size_t { in_ks, in_n };
  study.fits = {
      {"exponent of dt_max in ks", "ks_structural",
       "least-squares slope of log dt_max vs log ks_structural (all three ks scaled together, "
       "n = 10, kd = 0); theory: the same fit of the predictions (-1/2)"},
      {"exponent of dt_max in n", "n",
       "slope of log dt_max vs log n (default ks, kd = 0); theory: the same fit of the "
       "predictions"},
  };
  if (find_problem(study.problem) == nullptr) return study;
  std::vector<ClothPoint> points;
  for (double f :
       o.quick ? std::vector<double>{0.1, 0.3, 1.0} : std::vector<double>{0.1, 0.3, 1.0, 3.0})
    points.push_back({f, 10, 0.0});
  for (long n : o.quick ? std::vector<long>{6} : std::vector<long>{6, 14})
    points.push_back({1.0, n, 0.0});
  points.push_back({1.0, 10, 1.0});  // the default dampers
  for (const ClothPoint& c : points) {
    StepLimitPoint point{cloth_assignments(c), {}};
    if (c.kd == 0.0) {
      if (c.n == 10) point.fits.push_back(in_ks);
      if (c.stiffness_factor == 1.0) point.fits.push_back(in_n);
    }
    study.points.push_back(std::move(point));
  }
  return study;
}

}  // namespace

std::vector<StabilityRow> cloth_rows(const IntegratorEntry& method, const StabilityOptions& o) {
  return step_limit_rows(cloth_study(o), method, o);
}

}  // namespace odestudy::stability
