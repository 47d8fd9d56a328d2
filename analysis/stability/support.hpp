// What the stability studies (analysis/stability/*.cpp, one file per StabilityTest) share: the
// building blocks of their rows, and the entry of each study. Internal to analysis/stability/;
// the public interface is analysis/stability.hpp.
//
// A new study is a file here with its rows function, declared below, a StabilityTest value
// and its line in studies.cpp.
#pragma once

#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <string>
#include <utility>

#include "odestudy/analysis/driver.hpp"
#include "odestudy/analysis/stability.hpp"

namespace odestudy::stability {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kPi = std::numbers::pi;

// The eigenvalues of x'' + 2 zeta x' + x = 0 in first-order form (omega = 1).
std::pair<Complex, Complex> oscillator_eigenvalues(double zeta);

// Why an adaptive method has no fixed-step stability limit.
std::string adaptive_reason(const MethodInfo& info);
// Why `method` cannot be measured on p, or nullopt.
std::optional<std::string> not_measurable(const IntegratorEntry& method, const Problem& p);
// |R| > 1 + kAmplificationMargin, or R not finite.
bool unstable(Complex R);

// A run that fails (a solver error, not a blow-up) says nothing about the dynamics: it counts
// as neither diverging nor exploding, and the first one is reported.
struct Failures {
  long count = 0;
  std::string first;
  void record(const RunResult& r, double h);
  std::string note() const;
};

// f with its results kept: the two onset searches of a test walk the same grid of runs.
template <class F>
auto memoized(F f) {
  using Result = decltype(f(0.0));
  return [f = std::move(f), seen = std::map<double, Result>()](double s) mutable {
    auto it = seen.find(s);
    if (it == seen.end()) it = seen.emplace(s, f(s)).first;
    return it->second;
  };
}

StabilityRow make_row(StabilityTest test, const IntegratorEntry& method, std::string quantity);
StabilityRow na_row(StabilityTest test, const IntegratorEntry& method, std::string reason);
// A limit from theory: +inf means unconditional.
void set_theory(StabilityRow& row, std::optional<double> value, double scale = 1.0);
// A measured onset: none up to the probe bound means unconditional.
void set_measured(StabilityRow& row, std::optional<double> onset, double scale = 1.0);
// The onset grid: fine for one-step probes, coarser where every point is a run.
OnsetSearch grid(const StabilityOptions& o, double start, bool runs);
inline const StabilityTheory* theory_of(const IntegratorEntry& method) {
  return stability_theory(method.info.name);
}

// The studies, one file each.
std::vector<StabilityRow> linear_rows(const IntegratorEntry& method, const StabilityOptions& o);
std::vector<StabilityRow> oscillator_rows(const IntegratorEntry& method, const StabilityOptions& o);
std::vector<StabilityRow> decay_rows(const IntegratorEntry& method, const StabilityOptions& o);
std::vector<StabilityRow> rotating_rows(const IntegratorEntry& method, const StabilityOptions& o);
std::vector<StabilityRow> spring_rows(const IntegratorEntry& method, const StabilityOptions& o);
std::vector<StabilityRow> cloth_rows(const IntegratorEntry& method, const StabilityOptions& o);

}  // namespace odestudy::stability
