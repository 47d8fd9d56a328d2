// Work-precision: the error at the end time against wall time and against force (right-hand
// side) evaluations, on the damped spring and on the cloth at n = 16 and 32, soft and stiff.
// Every fixed-step integrator of the registry runs over step counts 1, 2, 4, ... (the
// linearized implicit ones with CHOLMOD, their default, and with IC(0) CG); CVODE BDF
// (KLU, GMRES, and GMRES preconditioned by CHOLMOD), CVODE Adams (Newton and fixed-point) and
// ARKODE's adaptive Dormand-Prince run over tolerances rtol = atol = 1e-1, 1e-2, ... . Each point
// goes through the project's driver (analysis/driver.hpp): the same counters, the same divergence
// detection. Failed and diverged points are written with their status and message and no error
// (gaps, not drops).
//
// Error: mixed-max norm (analysis/norms.hpp) at t_end against make_reference() (exact where
// the problem has one, else CVODE BDF at a tight rtol, its floor estimated from an rtol/10
// run). A sweep stops refining once its error is within 10 x that floor.
//
// Timing: one warm-up run, then the median of R timed runs (--repetitions, default 3) of the
// whole integration (integrator init included, construction not). A warm-up longer than
// kLongRun is itself the measurement (R = 1, stated per point), and so is every failed or
// diverged run. A sweep also stops after a run longer than the run cap, or when the next point
// (predicted as twice the last) would take its method over the method budget; the stop reason
// is written. Everything runs on one thread.
//
// The target: on the stiff cloth at an end-time error of 1e-2, the time of our fastest method
// (the hand-written ones: explicit, symplectic and implicit families) over the time of CVODE's
// fastest configuration, both interpolated log-log along their sweeps. The same comparison at
// every decade of error says where CVODE wins.
//
// usage: bench_work_precision [--smoke] [--out FILE] [--repetitions N] [--case LABEL]...
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bench/bench_support.hpp"
#include "odestudy/analysis/driver.hpp"
#include "odestudy/analysis/norms.hpp"
#include "odestudy/analysis/reference.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"

namespace odestudy::bench {

namespace {

using nlohmann::json;

constexpr double kTargetError = 1e-2;
constexpr double kRequiredRatio = 0.5;  // our fastest / CVODE's fastest at kTargetError
constexpr double kLongRun = 0.3;        // [s] a first run this long is not repeated
constexpr double kFloorMargin = 10.0;   // refinement stops at this multiple of the floor

// The largest system the Newton + sparse LU methods run on: at n = 32 (6144 unknowns) one
// step takes about a second (bench_steps), and a large step over ten, beyond the time budget.
constexpr Eigen::Index kNewtonLuLimit = 1536;
bool newton_lu(const std::string& method) {
  return method == "implicit-euler" || method == "implicit-midpoint";
}

struct Case {
  std::string label;
  std::string problem;
  std::vector<std::string> settings;
  double t_end = 1.0;
  double reference_rtol = 1e-12;
  bool target = false;  // a stiff-cloth case: the 1e-2 ratio is checked here
};

struct Limits {
  int repetitions = 3;
  double run_cap = 3.0;         // [s]
  double method_budget = 10.0;  // [s]
  long max_steps = 1L << 17;
  std::vector<double> tolerances;
  std::vector<double> levels;  // errors at which methods are compared
};

// The cloth settings of the two stiffness levels. Stiff: the default cloth (structural
// springs 1e4 N/m, damping 1 N s/m): explicit steps are limited to about 2e-4 s at n = 32 by
// the damping rate and the highest spring frequency. Soft: every spring and damper a hundred
// times weaker, limits a hundred times wider.
const std::vector<std::string> kStiff = {"ks_structural=10000", "ks_shear=1000", "ks_bend=100",
                                         "kd=1"};
const std::vector<std::string> kSoft = {"ks_structural=100", "ks_shear=10", "ks_bend=1", "kd=0.01"};

std::vector<std::string> with(std::vector<std::string> base, const std::string& extra) {
  base.insert(base.begin(), extra);
  return base;
}

std::vector<Case> full_cases() {
  return {
      {"damped-spring", "damped-spring", {}, 5.0, 1e-12, false},
      {"cloth-16-soft", "cloth", with(kSoft, "n=16"), 0.1, 1e-11, false},
      {"cloth-16-stiff", "cloth", with(kStiff, "n=16"), 0.1, 1e-11, true},
      {"cloth-32-soft", "cloth", with(kSoft, "n=32"), 0.1, 1e-9, false},
      {"cloth-32-stiff", "cloth", with(kStiff, "n=32"), 0.1, 1e-9, true},
  };
}

std::vector<Case> smoke_cases() {
  return {
      {"damped-spring", "damped-spring", {}, 1.0, 1e-10, false},
      {"cloth-4-stiff", "cloth", with(kStiff, "n=4"), 0.05, 1e-10, true},
  };
}

std::vector<double> decades(int from, int to) {  // 10^-from .. 10^-to
  std::vector<double> v;
  for (int k = from; k <= to; ++k) v.push_back(std::pow(10.0, -k));
  return v;
}

struct Variant {
  std::string label;
  const IntegratorEntry* entry = nullptr;
  std::vector<std::string> options;  // "name=value" on top of the entry's defaults

  bool adaptive() const { return entry->info.adaptive; }
  bool ours() const {
    const Family f = entry->info.family;
    return f == Family::explicit_rk || f == Family::symplectic || f == Family::implicit;
  }
  bool cvode() const { return entry->info.family == Family::reference; }
};

// Every integrator of the registry: in each of its configurations below, or once with its
// defaults when it has none.
std::vector<Variant> variants() {
  struct Configuration {
    std::string label, method;
    std::vector<std::string> options;
  };
  const std::vector<Configuration> configurations = {
      {"cvode-bdf-klu", "cvode-bdf", {"linear_solver=klu"}},
      {"cvode-bdf-spgmr", "cvode-bdf", {"linear_solver=spgmr"}},
      // GMRES right-preconditioned by CHOLMOD's factor of the velocity block.
      {"cvode-bdf-spgmr-cholmod", "cvode-bdf", {"linear_solver=spgmr", "preconditioner=cholmod"}},
      {"cvode-adams", "cvode-adams", {}},
      {"cvode-adams-fixed-point", "cvode-adams", {"nonlinear_solver=fixed-point"}},
      // The linearized implicit methods with their default solver (cholmod) and with IC(0) CG.
      {"baraff-witkin", "baraff-witkin", {}},
      {"baraff-witkin-ic", "baraff-witkin", {"solver=ic"}},
      {"implicit-euler-cg", "implicit-euler-cg", {}},
      {"implicit-euler-cg-ic", "implicit-euler-cg", {"solver=ic"}},
  };
  std::vector<Variant> list;
  for (const IntegratorEntry& e : integrator_registry()) {
    bool configured = false;
    for (const Configuration& c : configurations) {
      if (c.method != e.info.name) continue;
      list.push_back({c.label, &e, c.options});
      configured = true;
    }
    if (!configured) list.push_back({e.info.name, &e, {}});
  }
  return list;
}

json parameters_text(const Parameters& p) {
  json j = json::object();
  for (const ParameterSpec& s : p.specs()) j[s.name] = p.text(s.name);
  return j;
}

json number(std::optional<double> x) {
  return x && std::isfinite(*x) ? json(*x) : json();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

struct Point {
  double value = 0.0;  // step count or rtol
  RunResult run;       // of the first run
  long internal_steps = 0;
  std::optional<double> error;
  std::vector<double> times;  // the timed runs
  double seconds = 0.0;       // their median
  bool ok() const { return run.status == RunStatus::ok && error.has_value(); }
};

struct Sweep {
  Variant variant;
  std::optional<std::string> not_applicable;
  std::vector<Point> points;
  std::string stop;
  double spent = 0.0;  // wall time of all runs of the sweep, warm-ups included
};

struct Measurement {
  const Problem& problem;
  const Vec& reference;
  double floor;
  double t_end;
  const Limits& limits;
};

Point measure(const Measurement& m, const Variant& v, double value, double& spent) {
  Parameters options(v.entry->options);
  for (const std::string& o : v.options) {
    const auto [name, text] = split_assignment(o);
    options.set(name, text);
  }
  RunSpec spec;
  spec.t_end = m.t_end;
  if (v.adaptive()) {
    options.set_value("rtol", value);
    options.set_value("atol", value);
    spec.steps = 1;  // one call to t_end: the method chooses its own steps
  } else {
    spec.steps = static_cast<long>(value);
  }
  Point p;
  p.value = value;
  const auto once = [&](bool first) {
    const auto integrator = v.entry->make(options);
    m.problem.reset_counters();
    RunResult r = integrate(m.problem, *integrator, spec);
    spent += r.wall_seconds;
    if (first) {
      p.internal_steps = v.adaptive() ? adaptive_internal_steps(*integrator) : spec.steps;
      p.run = std::move(r);
      return p.run.wall_seconds;
    }
    return r.wall_seconds;
  };
  const double first = once(true);
  if (p.run.status == RunStatus::ok) {
    const double e = mixed_error(p.run.y_final, m.reference);
    if (std::isfinite(e)) p.error = e;
  }
  if (p.ok() && first < kLongRun) {
    for (int r = 0; r < m.limits.repetitions; ++r) p.times.push_back(once(false));
  } else {
    p.times.push_back(first);
  }
  p.seconds = median(p.times);
  return p;
}

Sweep run_sweep(const Measurement& m, const Variant& v) {
  Sweep s;
  s.variant = v;
  if (auto why = v.entry->make(Parameters(v.entry->options))->not_applicable(m.problem)) {
    s.not_applicable = *why;
    s.stop = "not applicable";
    return s;
  }
  if (newton_lu(v.entry->info.name) && m.problem.initial_state().size() > kNewtonLuLimit) {
    s.stop = fmt::format("skipped: Newton with a sparse LU above {} unknowns (seconds a step)",
                         kNewtonLuLimit);
    return s;
  }
  std::vector<double> values;
  if (v.adaptive()) {
    values = m.limits.tolerances;
  } else {
    for (long n = 1; n <= m.limits.max_steps; n *= 2) values.push_back(static_cast<double>(n));
  }
  const double stop_error = kFloorMargin * m.floor;
  s.stop = "end of the sweep";
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i > 0) {
      const Point& last = s.points.back();
      const double next = 2.0 * last.run.wall_seconds;
      const double runs = last.ok() && next < kLongRun ? 1.0 + m.limits.repetitions : 1.0;
      if (s.spent + next * runs > m.limits.method_budget) {
        s.stop = fmt::format("method budget: the next point would take the sweep over {:g} s",
                             m.limits.method_budget);
        break;
      }
    }
    s.points.push_back(measure(m, v, values[i], s.spent));
    const Point& p = s.points.back();
    if (p.ok() && *p.error <= stop_error) {
      s.stop =
          fmt::format("error {:.2e} within {:g} x the reference floor", *p.error, kFloorMargin);
      break;
    }
    if (p.run.wall_seconds > m.limits.run_cap) {
      s.stop = fmt::format("run cap: one run took {:.3g} s > {:g} s", p.run.wall_seconds,
                           m.limits.run_cap);
      break;
    }
  }
  return s;
}

// The cost of reaching an error: interpolated log-log between the two consecutive ok points
// of the sweep (in sweep order) where the error first falls to `level` or below. When the
// first ok point is already there, its cost is an upper bound (`bound`).
struct Reach {
  double seconds = 0.0;
  double rhs_evals = 0.0;
  bool bound = false;
};

std::optional<Reach> reach(const Sweep& s, double level) {
  const Point* previous = nullptr;
  for (const Point& p : s.points) {
    if (!p.ok()) continue;
    const auto evals = static_cast<double>(p.run.evals.rhs);
    if (*p.error <= level) {
      if (previous == nullptr || *p.error <= 0.0) return Reach{p.seconds, evals, true};
      const double e0 = std::log(*previous->error), e1 = std::log(*p.error);
      const double w = (std::log(level) - e0) / (e1 - e0);
      const auto lerp = [w](double a, double b) {
        return std::exp(std::log(a) + w * (std::log(b) - std::log(a)));
      };
      return Reach{
          lerp(previous->seconds, p.seconds),
          lerp(std::max(1.0, static_cast<double>(previous->run.evals.rhs)), std::max(1.0, evals)),
          false};
    }
    previous = &p;
  }
  return std::nullopt;
}

struct Best {
  const Sweep* sweep = nullptr;
  Reach at;
};

template <class Pick>
std::optional<Best> fastest(const std::vector<Sweep>& sweeps, double level, const Pick& pick) {
  std::optional<Best> best;
  for (const Sweep& s : sweeps) {
    if (!pick(s.variant)) continue;
    const auto r = reach(s, level);
    if (r && (!best || r->seconds < best->at.seconds)) best = Best{&s, *r};
  }
  return best;
}

// The fastest of ours, of CVODE and of the peers at an error level, and ours / CVODE.
struct Comparison {
  std::optional<Best> ours, cvode, peer;
  std::optional<double> ratio;
};

Comparison compare(const std::vector<Sweep>& sweeps, double level) {
  Comparison c;
  c.ours = fastest(sweeps, level, [](const Variant& v) { return v.ours(); });
  c.cvode = fastest(sweeps, level, [](const Variant& v) { return v.cvode(); });
  c.peer = fastest(sweeps, level, [](const Variant& v) { return !v.ours() && !v.cvode(); });
  if (c.ours && c.cvode) c.ratio = c.ours->at.seconds / c.cvode->at.seconds;
  return c;
}

json best_json(const std::optional<Best>& b) {
  if (!b) return json();
  return {{"method", b->sweep->variant.label},
          {"seconds", b->at.seconds},
          {"rhs_evals", b->at.rhs_evals},
          {"upper_bound", b->at.bound}};
}

json point_json(const Point& p, bool adaptive, double floor) {
  const RunResult& r = p.run;
  return {{adaptive ? "rtol" : "steps", p.value},
          {"status", run_status_name(r.status)},
          {"message", r.message},
          {"error", number(p.error)},
          {"below_floor", p.error ? json(*p.error <= floor) : json()},
          {"seconds", p.seconds},
          {"repetitions", p.times.size()},
          {"times", p.times},
          {"rhs_evals", r.evals.rhs},
          {"jacobian_evals", r.evals.jacobian},
          {"steps", p.internal_steps},
          {"steps_done", r.steps_done},
          {"newton_iterations", r.totals.newton_iterations},
          {"linear_iterations", r.totals.linear_iterations},
          {"linear_solves", r.totals.linear_solves}};
}

std::string group(const Variant& v) {
  return v.ours() ? "ours" : v.cvode() ? "cvode" : "peer";
}

json run_case(const Case& c, const Limits& limits) {
  const auto started = std::chrono::steady_clock::now();
  const auto problem = make_problem(c.problem, c.settings);
  const auto ref_start = std::chrono::steady_clock::now();
  const Reference ref = make_reference(*problem, 0.0, {c.t_end}, c.reference_rtol);
  const double ref_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - ref_start).count();
  fmt::print("== {} ({} unknowns, t_end = {:g}): reference {} rtol {:g}, floor {:.2e}, {:.1f} s\n",
             c.label, problem->initial_state().size(), c.t_end, ref.source, ref.rtol, ref.floor,
             ref_seconds);
  const Measurement m{*problem, ref.states.front(), ref.floor, c.t_end, limits};

  std::vector<Sweep> sweeps;
  for (const Variant& v : variants()) {
    sweeps.push_back(run_sweep(m, v));
    const Sweep& s = sweeps.back();
    long ok = 0, diverged = 0, failed = 0;
    for (const Point& p : s.points) {
      ok += p.ok() ? 1 : 0;
      diverged += p.run.status == RunStatus::diverged ? 1 : 0;
      failed += p.run.status == RunStatus::failed ? 1 : 0;
    }
    const auto at = reach(s, kTargetError);
    fmt::print("  {:<24} {:>2} ok {:>2} diverged {:>2} failed  {:>6.2f} s  at 1e-2: {:<12} {}\n",
               s.variant.label, ok, diverged, failed, s.spent,
               at ? fmt::format("{}{:.3g} s", at->bound ? "<=" : "", at->seconds) : "-", s.stop);
    std::cout.flush();
  }

  json methods = json::array();
  for (const Sweep& s : sweeps) {
    const bool adaptive = s.variant.adaptive();
    json points = json::array();
    for (const Point& p : s.points) points.push_back(point_json(p, adaptive, ref.floor));
    json at = json::object();
    for (double level : limits.levels) {
      const auto r = reach(s, level);
      at[fmt::format("{:g}", level)] =
          r ? json{{"seconds", r->seconds}, {"rhs_evals", r->rhs_evals}, {"upper_bound", r->bound}}
            : json();
    }
    methods.push_back({{"label", s.variant.label},
                       {"method", s.variant.entry->info.name},
                       {"family", family_name(s.variant.entry->info.family)},
                       {"group", group(s.variant)},
                       {"adaptive", adaptive},
                       {"sweep", adaptive ? "rtol = atol" : "steps"},
                       {"options", s.variant.options},
                       {"not_applicable", s.not_applicable ? json(*s.not_applicable) : json()},
                       {"stop", s.stop},
                       {"sweep_seconds", s.spent},
                       {"points", points},
                       {"at_error", at}});
  }

  // Fastest of each group at every error level (levels within the floor margin are left out).
  json comparison = json::array();
  fmt::print("  {:>8}  {:<32} {:<32} {:>8}\n", "error", "our fastest", "CVODE's fastest", "ratio");
  for (double level : limits.levels) {
    if (level <= kFloorMargin * ref.floor) continue;
    const auto [ours, cvode, peer, ratio] = compare(sweeps, level);
    std::string winner = "-";
    if (ours && cvode)
      winner = *ratio < 1.0 ? "ours" : "cvode";
    else if (ours)
      winner = "ours (CVODE did not reach it)";
    else if (cvode)
      winner = "cvode (ours did not reach it)";
    comparison.push_back({{"error", level},
                          {"ours", best_json(ours)},
                          {"cvode", best_json(cvode)},
                          {"peer", best_json(peer)},
                          {"ratio", number(ratio)},
                          {"winner", winner}});
    const auto name = [](const std::optional<Best>& b) {
      return b ? fmt::format("{} {}{:.3g} s", b->sweep->variant.label, b->at.bound ? "<=" : "",
                             b->at.seconds)
               : std::string("-");
    };
    fmt::print("  {:>8.0e}  {:<32} {:<32} {:>8}\n", level, name(ours), name(cvode),
               ratio ? fmt::format("{:.3g}", *ratio) : "-");
  }

  json target;
  if (c.target) {
    const auto [ours, cvode, peer, ratio] = compare(sweeps, kTargetError);
    target = {
        {"error", kTargetError},      {"ours", best_json(ours)},
        {"cvode", best_json(cvode)},  {"ratio", number(ratio)},
        {"required", kRequiredRatio}, {"met", ratio ? json(*ratio <= kRequiredRatio) : json()}};
    fmt::print("  target at {:g}: ours / CVODE = {}{}\n", kTargetError,
               ratio ? fmt::format("{:.3g}", *ratio) : "-",
               ratio ? (*ratio <= kRequiredRatio ? " (met, <= 0.5)" : " (missed, > 0.5)") : "");
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  fmt::print("  case total {:.1f} s\n", seconds);
  return {{"label", c.label},
          {"problem", c.problem},
          {"settings", c.settings},
          {"parameters", parameters_text(problem->parameters())},
          {"unknowns", problem->initial_state().size()},
          {"t_end", c.t_end},
          {"reference",
           {{"source", ref.source},
            {"rtol", ref.rtol},
            {"floor", ref.floor},
            {"floor_method", ref.floor_method},
            {"exact_error", number(ref.exact_error)},
            {"rhs_evals", ref.cost.rhs},
            {"seconds", ref_seconds}}},
          {"stop_error", kFloorMargin * ref.floor},
          {"methods", methods},
          {"comparison", comparison},
          {"target", target},
          {"seconds", seconds}};
}

struct Flags {
  bool smoke = false;
  std::string out;
  int repetitions = 3;
  std::vector<std::string> cases;  // labels; empty: all
};

std::vector<std::string> case_labels(bool smoke) {
  std::vector<std::string> labels;
  for (const Case& c : smoke ? smoke_cases() : full_cases()) labels.push_back(c.label);
  return labels;
}

[[noreturn]] void usage_error(const std::string& line) {
  std::cerr << "bench_work_precision: " << line << "\n";
  std::exit(2);
}

Flags parse(int argc, char** argv) {
  Flags f;
  const std::string accepted =
      "accepted: --smoke, --out FILE, --repetitions N (1 to 100), --case LABEL";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&](const char* what) {
      if (i + 1 >= argc) usage_error(fmt::format("{}: missing value; expected {}", a, what));
      return std::string(argv[++i]);
    };
    if (a == "--smoke") {
      f.smoke = true;
    } else if (a == "--out") {
      f.out = value("a file path");
      if (f.out.empty()) usage_error("--out: invalid value '': expected a file path");
    } else if (a == "--repetitions") {
      const std::string v = value("an integer from 1 to 100");
      std::size_t used = 0;
      int n = 0;
      try {
        n = std::stoi(v, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != v.size() || v.empty() || n < 1 || n > 100)
        usage_error(
            fmt::format("--repetitions: invalid value '{}': expected an integer from 1 "
                        "to 100",
                        v));
      f.repetitions = n;
    } else if (a == "--case") {
      f.cases.push_back(value("a case label"));
    } else if (a == "--help" || a == "-h") {
      std::cout << "usage: bench_work_precision [--smoke] [--out FILE] [--repetitions N] "
                   "[--case LABEL]...\n"
                   "  --smoke          tiny cases and short sweeps (a check, seconds)\n"
                   "  --out FILE       write the results as JSON\n"
                   "  --repetitions N  timed runs after the warm-up, median (default 3)\n"
                   "  --case LABEL     run only this case (repeatable); labels: "
                << fmt::format("{}", fmt::join(case_labels(false), ", "))
                << " (--smoke: " << fmt::format("{}", fmt::join(case_labels(true), ", ")) << ")\n";
      std::exit(0);
    } else {
      usage_error(fmt::format("unknown flag '{}'; {}", a, accepted));
    }
  }
  for (const std::string& c : f.cases) {
    const auto labels = case_labels(f.smoke);
    if (std::find(labels.begin(), labels.end(), c) == labels.end())
      usage_error(fmt::format("--case: invalid value '{}': expected one of {}", c,
                              fmt::join(labels, ", ")));
  }
  return f;
}

int run(int argc, char** argv) {
  const Flags f = parse(argc, argv);
  std::ofstream out;
  if (!f.out.empty()) {
    out.open(f.out);
    if (!out) usage_error(fmt::format("--out: invalid value '{}': cannot write that file", f.out));
  }
  set_threads(1);
  Limits limits;
  limits.repetitions = f.smoke ? 1 : f.repetitions;
  limits.levels = decades(1, 8);
  if (f.smoke) {
    limits.run_cap = 0.02;
    limits.method_budget = 0.1;
    limits.max_steps = 256;
    limits.tolerances = decades(2, 5);
  } else {
    limits.tolerances = decades(1, 10);
  }
  const auto started = std::chrono::steady_clock::now();
  json cases = json::array();
  for (const Case& c : f.smoke ? smoke_cases() : full_cases()) {
    if (f.cases.empty() || std::find(f.cases.begin(), f.cases.end(), c.label) != f.cases.end())
      cases.push_back(run_case(c, limits));
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  fmt::print("total {:.1f} s\n", seconds);
  if (!f.out.empty()) {
    const json doc = {
        {"benchmark", "bench_work_precision"},
        {"smoke", f.smoke},
        {"error_norm", kErrorNormName},
        {"target_error", kTargetError},
        {"required_ratio", kRequiredRatio},
        {"timing",
         {{"statistic", "median"},
          {"warmup_runs", 1},
          {"repetitions", limits.repetitions},
          {"long_run_seconds", kLongRun},
          {"threads", 1},
          {"note", fmt::format("one warm-up run, then the median of {} timed runs of the whole "
                               "integration (init included); a warm-up longer than {:g} s, and "
                               "every failed or diverged run, is itself the measurement",
                               limits.repetitions, kLongRun)}}},
        {"limits",
         {{"run_cap_seconds", limits.run_cap},
          {"method_budget_seconds", limits.method_budget},
          {"max_steps", limits.max_steps},
          {"tolerances", limits.tolerances},
          {"floor_margin", kFloorMargin}}},
        {"seconds", seconds},
        {"cases", cases},
    };
    out << doc.dump(1) << "\n";
    if (!out.flush()) {
      std::cerr << "bench_work_precision: writing " << f.out << " failed\n";
      return 1;
    }
  }
  return 0;
}

}  // namespace

}  // namespace odestudy::bench

int main(int argc, char** argv) {
  return odestudy::bench::run(argc, argv);
}
