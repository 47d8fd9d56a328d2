// Energy drift and numerical damping, measured on long runs of the undamped problems.
//
// The runs of each (problem, method): a sweep at omega h = 0.2, 0.1, 0.05 (omega the fastest
// mode at the initial state) over 100 fastest periods, and one long run at omega h = 0.5 over
// 1e4 periods; problems of more than 100 unknowns (the cloth, whose fastest period is ~3 ms)
// run over 1/4 and all of their default end time instead. --quick: 20 and 100 periods, 1/40
// and 1/10 of the end time.
//
// Energy error. e_k = (E(y_k) - E0) / S with S = |E0|, or the peak kinetic energy of the run
// when E0 = 0 (the cloth starts flat, at rest and unstressed: E0 = 0). Reported: max_k |e_k|,
// the secular drift rate (least-squares slope of e against t) and the behaviour, from the
// mean of e over the first and over the last quarter of the run:
//   growing / decaying  the mean moved by more than e's spread (max - min) within the first or
//                       within the last quarter, whichever is smaller, and by more than the
//                       round-off floor 10 N eps: the error has a secular part (a linear drift
//                       moves the mean by 3/4 of the drift and spreads a quarter by 1/4 of it;
//                       an exponential growth barely spreads the first quarter, a decay that
//                       has run its course not the last); the sign says which,
//   bounded             otherwise: a symplectic method's error oscillates about a level it
//                       reaches early and keeps, so both quarters have the same mean and the
//                       same spread.
// For the fixed-step methods whose error stays bounded at every step size the order of max |e|
// in h is fitted (points below 100 N eps are left out as round-off); the others say why not.
// Adaptive methods have no order row: their error follows the tolerance, not the step.
//
// Numerical damping. The same problem at rest, without damping and external loads (kd = 0,
// g = 0, spin = 0, stretch = 0 where the problem has those parameters), is started displaced
// along its fastest mode (analysis/spectrum.hpp) by 1e-5 of its size, so that one linear mode
// is excited. The modal velocity q_k = u^T M v_k of a linear method then obeys a recurrence of
// degree 2, q_{k+2} = c1 q_{k+1} + c2 q_k, fitted by least squares over the run
// (fit_recurrence); its root lambda gives the effective damping ratio the method adds,
// zeta = -ln|lambda| / |ln lambda| (the log decrement of the numerical oscillation), beside the
// theory of the one-step map (implicit Euler: |lambda| = 1/sqrt(1 + omega^2 h^2), arg lambda =
// atan(omega h)).
//
// Constraint relaxation. verlet-constrained on the cloth with rigid links, for several numbers
// of Gauss-Seidel sweeps, 0 (plain Verlet, the links only springs) the baseline: the largest and
// the final relative link violation of the run.
#pragma once

#include <algorithm>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "odestudy/analysis/driver.hpp"
#include "odestudy/analysis/stability.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy {

enum class Behaviour { bounded, growing, decaying };
std::string_view behaviour_name(Behaviour b);

// A signal e(t_k) over a run [t0, t_end], accumulated without storing it: least-squares slope
// (Welford's update), max |e|, and the mean and the spread over the first and the last
// quarter.
class Trend {
 public:
  Trend(double t0, double t_end) : t0_(t0), quarter_((t_end - t0) / 4.0) {}
  void add(double t, double e);
  double slope() const { return c_tt_ > 0.0 ? c_te_ / c_tt_ : 0.0; }
  double max_abs() const { return max_abs_; }
  // The criterion of the header comment; floor is in the units of e.
  Behaviour behaviour(double floor) const;

 private:
  double t0_, quarter_;
  long n_ = 0;
  double mean_t_ = 0.0, mean_e_ = 0.0, c_tt_ = 0.0, c_te_ = 0.0;
  double max_abs_ = 0.0;
  struct Quarter {
    long n = 0;
    double sum = 0.0;
    double min = std::numeric_limits<double>::infinity();
    double max = -std::numeric_limits<double>::infinity();
    void add(double e) {
      ++n;
      sum += e;
      min = std::min(min, e);
      max = std::max(max, e);
    }
    double mean() const { return sum / static_cast<double>(n); }
  };
  Quarter first_, last_;
};

// The round-off floor of a quantity accumulated over `steps` steps: 10 N eps.
double roundoff_floor(long steps);

// One run with its normalized energy error.
struct EnergyRun {
  RunResult result;
  double max_relative_error = 0.0;
  double drift_rate = 0.0;  // d e / d t [1/s]
  Behaviour behaviour = Behaviour::bounded;
  std::string normalization;  // "|E0|" or "peak kinetic energy (E0 = 0)"
  // (t, e) at about 200 times: of each window of steps, the sample of largest |e|.
  std::vector<std::pair<double, double>> series;
};
// Requires p.energy(); throws std::invalid_argument otherwise. A run that blows up counts as
// growing, with the statistics of its steps before.
EnergyRun energy_run(const Problem& p, Integrator& integrator, const RunSpec& spec);

// The damping a method adds to the fastest mode of p at step h (p: its modal configuration).
struct ModalDamping {
  std::optional<ModeResponse> measured;  // nullopt: the run failed or no recurrence fits
  std::optional<ModeResponse> theory;    // from StabilityTheory::undamped_mode
  double omega = 0.0;                    // of the fastest mode
  double omega_h = 0.0;
  std::string note;
};
ModalDamping modal_damping(const Problem& p, const IntegratorEntry& method, double h,
                           double periods);

// The assignments that make a problem undamped (every parameter named kd set to 0) and, for the
// modal runs, also at rest and free of external loads (g = 0, spin = 0, stretch = 0); nullopt
// when the problem has no energy.
struct EnergyCase {
  std::vector<std::string> undamped;
  std::vector<std::string> modal;
};
std::optional<EnergyCase> energy_case(std::string_view problem);

struct EnergyOptions {
  std::optional<double> dt;     // one step size for every row, instead of the sweep
  std::optional<double> t_end;  // one end time for every row (see the header comment)
  bool quick = false;
  std::function<void(const std::string&)> progress;
};

struct EnergyRow {
  std::string problem, integrator;
  std::string status;  // "ok", "diverged", "failed", "n/a", "skipped"
  std::string reason;
  double dt = 0.0, t_end = 0.0, omega_h = 0.0;
  long steps = 0;
  std::optional<double> max_relative_error, drift_rate;
  std::optional<Behaviour> behaviour;
  std::optional<double> damping_ratio, damping_ratio_theory;
  std::optional<double> frequency_ratio, frequency_ratio_theory;
  std::string normalization;
  std::vector<std::pair<double, double>> series;  // the relative error over time (EnergyRun)
};

struct EnergyOrder {
  std::string problem, integrator;
  std::optional<double> observed;
  int expected = 0;
  std::vector<double> dts;  // the points fitted
  std::string note;
};

struct ConstraintRow {
  long iterations = 0;
  double dt = 0.0, t_end = 0.0;
  std::string status;
  std::optional<double> max_violation, final_violation;
};

struct EnergyReport {
  std::vector<EnergyRow> rows;
  std::vector<EnergyOrder> orders;
  std::vector<ConstraintRow> constraints;
  std::string constraints_note;  // what was run, or why not
};

// Every (problem, method) pair. `requested`: the methods were named by the user, so costly
// pairs (direct linear solves on more than 200 unknowns) are run instead of skipped.
EnergyReport energy_report(const std::vector<std::string>& problems,
                           const std::vector<const IntegratorEntry*>& methods, bool requested,
                           const EnergyOptions& options);

}  // namespace odestudy
