#include "app/report_jobs.hpp"

#include <fmt/format.h>

#include <cmath>
#include <utility>

namespace odestudy::app {

namespace {

namespace fs = std::filesystem;

std::string num(double v) {
  return fmt::format("{}", v);
}

}  // namespace

std::vector<Job> report_jobs(bool quick, const fs::path& data) {
  std::vector<Job> j;
  const std::string q = quick ? "--quick" : "";
  auto with_quick = [&](std::vector<std::string> a) {
    if (quick) a.push_back(q);
    return a;
  };
  j.push_back(
      {"convergence", "convergence.json",
       with_quick({"convergence", "--json", "--csv", (data / "convergence.csv").string()})});
  j.push_back({"stability", "stability.json", with_quick({"stability", "--json"})});
  j.push_back({"energy", "energy.json", with_quick({"energy", "--json"})});

  auto traj = [&](const std::string& part, const std::string& file, std::vector<std::string> a) {
    a.insert(a.begin(), "run");
    a.push_back("--trajectory");
    a.push_back((data / file).string());
    j.push_back({part, "", a});
  };
  // Decay: explicit Euler at k h = 0.5 (smooth), 1.5 (oscillating), 2.5 (diverging), beside
  // implicit Euler.
  for (double kh : {0.5, 1.5, 2.5})
    for (const char* m : {"explicit-euler", "implicit-euler"})
      traj("stability", fmt::format("decay_{}_{}.csv", m, kh),
           {"--problem", "exponential-decay", "--integrator", m, "--dt", num(kh), "--t-end",
            num(12 * kh)});
  // The rotating field's phase portrait: 200 steps of h = 0.1.
  for (const char* m : {"explicit-euler", "rk4", "verlet", "implicit-euler", "implicit-midpoint"})
    traj("stability", fmt::format("rotating_{}.csv", m),
         {"--problem", "rotating-field", "--integrator", m, "--dt", "0.1", "--t-end", "20"});
  // The anchored, over-damped spring (kd = 10): the exact motion creeps back to the rest
  // length without overshoot; explicit Euler overshoots it from h = 0.208 and explodes from
  // h = 0.225 (`odestudy stability --test spring` measures both).
  const std::vector<std::string> spring = {"--problem", "damped-spring", "--set", "anchored=true",
                                           "--set",     "spin=0",        "--set", "kd=10"};
  for (const auto& [dt, t_end] : std::vector<std::pair<const char*, const char*>>{
           {"0.05", "6.6"}, {"0.22", "6.6"}, {"0.25", "6.5"}}) {
    auto a = spring;
    a.insert(a.end(), {"--integrator", "explicit-euler", "--dt", dt, "--t-end", t_end});
    traj("stability", fmt::format("spring_explicit-euler_{}.csv", dt), a);
  }
  {
    auto a = spring;
    a.insert(a.end(), {"--integrator", "rk4", "--dt", "0.001", "--t-end", "6", "--every", "10"});
    traj("stability", "spring_reference.csv", a);
  }
  // Energy against time: the undamped spring and the undamped cloth.
  for (const char* m : {"explicit-euler", "symplectic-euler", "verlet", "velocity-verlet", "rk4",
                        "implicit-euler", "implicit-midpoint"})
    traj("energy", fmt::format("energy_spring_{}.csv", m),
         {"--problem", "damped-spring", "--set", "kd=0", "--integrator", m, "--dt", "0.05",
          "--t-end", quick ? "20" : "100", "--every", "2"});
  for (const char* m :
       {"symplectic-euler", "velocity-verlet", "rk4", "implicit-euler-cg", "baraff-witkin"})
    traj("energy", fmt::format("energy_cloth_{}.csv", m),
         {"--problem", "cloth", "--set", "kd=0", "--integrator", m, "--dt", "0.0005", "--t-end",
          quick ? "0.2" : "1", "--every", "10"});
  // Cloth snapshots: hanging (corners pinned) and falling onto a sphere.
  struct Snap {
    const char* name;
    const char* method;
    const char* dt;
    std::vector<std::string> sets;
  };
  const std::vector<std::string> hang = {};
  const std::vector<std::string> fall = {"pinned=none", "obstacle=sphere"};
  const std::vector<Snap> snaps = {
      {"hang_stable", "symplectic-euler", "0.0005", hang},
      {"hang_unstable", "symplectic-euler", "0.002", hang},
      {"hang_implicit-euler-cg", "implicit-euler-cg", "0.01", hang},
      {"hang_baraff-witkin", "baraff-witkin", "0.01", hang},
      {"fall_velocity-verlet", "velocity-verlet", "0.0005", fall},
      {"fall_verlet-constrained", "verlet-constrained", "0.0005", fall},
      {"fall_implicit-euler-cg", "implicit-euler-cg", "0.002", fall},
  };
  for (const auto& s : snaps) {
    std::vector<std::string> a = {"--problem", "cloth", "--integrator", s.method,
                                  "--dt",      s.dt,    "--t-end",      "1"};
    for (const auto& v : s.sets) a.insert(a.end(), {"--set", v});
    // Five snapshots; every step for a run expected to blow up, so that its last moments show.
    const long steps = std::lround(1.0 / std::stod(s.dt));
    a.insert(a.end(), {"--every", std::string(s.name).find("unstable") != std::string::npos
                                      ? std::string("1")
                                      : std::to_string(steps / 4)});
    traj("cloth", fmt::format("cloth_{}.csv", s.name), a);
    // The run summary (status, divergence step, penetration) beside the trajectory.
    a.insert(a.begin(), "run");
    a.push_back("--json");
    j.push_back({"cloth", fmt::format("cloth_{}.json", s.name), a});
  }
  // Constraint relaxation is part of `odestudy energy` (energy.json).
  return j;
}

}  // namespace odestudy::app
