#include "app/report_jobs.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <utility>

#include "app/common.hpp"
#include "odestudy/analysis/stability.hpp"
#include "odestudy/problems/network/spring_network.hpp"

namespace odestudy::app {

namespace {

namespace fs = std::filesystem;

using Args = std::vector<std::string>;

// Builds the list: every job is `odestudy ARGS` with its stdout in a data file, and its
// other files (--trajectory, --csv) under `data`.
class JobList {
 public:
  JobList(bool quick, fs::path data) : quick_(quick), data_(std::move(data)) {}

  // A sweep printing JSON: `odestudy ARGS --json [--quick] > NAME.json`.
  void sweep(const std::string& part, const std::string& name, Args args) {
    args.push_back("--json");
    if (quick_) args.push_back("--quick");
    jobs_.push_back({part, name + ".json", std::move(args)});
  }
  // A sweep that also writes its points as CSV (`--csv NAME.csv`).
  void sweep_with_csv(const std::string& part, const std::string& name, Args args) {
    args.insert(args.end(), {"--csv", file(name + ".csv")});
    sweep(part, name, std::move(args));
  }
  // One run with its trajectory and summary:
  // `odestudy run ARGS --trajectory NAME.csv --json > NAME.json`.
  void trajectory(const std::string& part, const std::string& name, Args args) {
    args.insert(args.begin(), "run");
    args.insert(args.end(), {"--trajectory", file(name + ".csv"), "--json"});
    jobs_.push_back({part, name + ".json", std::move(args)});
  }
  // One run, its summary only: `odestudy run ARGS --json > NAME.json`.
  void summary(const std::string& part, const std::string& name, Args args) {
    args.insert(args.begin(), "run");
    args.push_back("--json");
    jobs_.push_back({part, name + ".json", std::move(args)});
  }

  // A soft-body run that also writes its embedded surface: `... --surface NAME_surface.csv`
  // (and the triangles beside it, NAME_surface.triangles.csv).
  void trajectory_with_surface(const std::string& part, const std::string& name, Args args) {
    args.insert(args.end(), {"--surface", file(name + "_surface.csv")});
    trajectory(part, name, std::move(args));
  }
  // A command printing JSON that also writes a file: `odestudy ARGS FLAG FILE --json >
  // NAME.json` (collide's --cut).
  void json_with_file(const std::string& part, const std::string& name, Args args,
                      const std::string& flag, const std::string& file_name) {
    args.insert(args.end(), {flag, file(file_name)});
    json(part, name, std::move(args));
  }
  // Any other command printing JSON: `odestudy ARGS --json > NAME.json`.
  void json(const std::string& part, const std::string& name, Args args) {
    args.push_back("--json");
    jobs_.push_back({part, name + ".json", std::move(args)});
  }

  bool quick() const { return quick_; }
  std::vector<Job> take() { return std::move(jobs_); }

 private:
  std::string file(const std::string& name) const { return (data_ / name).string(); }
  bool quick_;
  fs::path data_;
  std::vector<Job> jobs_;
};

Args join(Args a, const Args& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// The convergence page: the audit per problem (the appendix tables), the local error of one
// step beside the global error, and Verlet with a naive start.
void convergence_jobs(JobList& j) {
  for (const char* p : {"exponential-decay", "rotating-field", "damped-spring", "cloth"})
    j.sweep_with_csv("convergence", fmt::format("convergence_{}", p),
                     {"convergence", "--problem", p});
  j.sweep("convergence", "convergence_local",
          {"convergence", "--problem", "rotating-field", "--local", "--integrator",
           "explicit-euler", "--integrator", "midpoint", "--integrator", "rk4"});
  j.sweep("convergence", "convergence_verlet-start",
          {"convergence", "--problem", "damped-spring", "--integrator", "verlet", "--opt",
           "start=euler"});
}

// The stability page: the bisections per test, and the runs its figures draw.
void stability_jobs(JobList& j) {
  for (const char* t : {"linear", "oscillator", "decay", "rotating", "spring", "cloth"})
    j.sweep("stability", fmt::format("stability_{}", t), {"stability", "--test", t});
  // The anchored, over-damped spring (kd = 10): explicit Euler smooth (h = 0.05), in the band
  // between overshoot (h = 0.208) and explosion (h = 0.225), and past it; symplectic Euler below
  // and above its limit (0.183) and Verlet past its own (0.098); the implicit methods past
  // explicit Euler's explosion; a fine RK4 run as the reference.
  const Args spring = {"--problem", "damped-spring", "--set", "anchored=true",
                       "--set",     "spin=0",        "--set", "kd=10"};
  for (const auto& [m, dt, t_end] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"explicit-euler", "0.05", "6.6"},
           {"explicit-euler", "0.22", "6.6"},
           {"explicit-euler", "0.25", "6.5"},
           {"symplectic-euler", "0.1", "6.5"},
           {"symplectic-euler", "0.19", "6.65"},
           {"verlet", "0.1", "6.5"},
           {"implicit-euler-cg", "0.25", "6.5"},
           {"baraff-witkin", "0.25", "6.5"},
           {"implicit-euler", "0.25", "6.5"}})
    j.trajectory("stability", fmt::format("stability_spring_{}_{}", m, dt),
                 join(spring, {"--integrator", m, "--dt", dt, "--t-end", t_end}));
  j.trajectory(
      "stability", "stability_spring_reference",
      join(spring, {"--integrator", "rk4", "--dt", "0.001", "--t-end", "6.6", "--every", "10"}));
  // Exponential decay at the k of the bisection (k = 4): k h = 0.5 (smooth), 1.5 (oscillating),
  // 2.5 (diverging), twelve steps each.
  for (const auto& [dt, t_end] : std::vector<std::pair<std::string, std::string>>{
           {"0.125", "1.5"}, {"0.375", "4.5"}, {"0.625", "7.5"}})
    for (const char* m : {"explicit-euler", "implicit-euler"})
      j.trajectory("stability", fmt::format("stability_decay_{}_{}", m, dt),
                   {"--problem", "exponential-decay", "--set", "k=4", "--integrator", m, "--dt", dt,
                    "--t-end", t_end});
  // The rotating field's phase portrait: the lecture's methods, 200 steps of h = 0.1.
  for (const char* m : {"explicit-euler", "midpoint", "rk4", "verlet", "implicit-euler"})
    j.trajectory(
        "stability", fmt::format("stability_rotating_{}", m),
        {"--problem", "rotating-field", "--integrator", m, "--dt", "0.1", "--t-end", "20"});
}

// The energy page: the energy study per problem, an ensemble of initial states carried by the
// oscillator (phase-space area), and the modified energy of the symplectic methods.
void energy_jobs(JobList& j) {
  for (const char* p : {"rotating-field", "damped-spring", "cloth"})
    j.sweep("energy", fmt::format("energy_{}", p), {"energy", "--problem", p});
  // The lecture's methods on the undamped spinning spring, omega h = 0.45, every tenth step to
  // t = 1000 s (about 700 periods): the energy error from the first steps on, for log axes.
  for (const char* m : {"explicit-euler", "midpoint", "rk4", "verlet", "implicit-euler"})
    j.trajectory("energy", fmt::format("energy_spring_{}", m),
                 {"--problem", "damped-spring", "--set", "kd=0", "--integrator", m, "--dt", "0.1",
                  "--t-end", j.quick() ? "100" : "1000", "--every", "10"});
  for (const char* m :
       {"explicit-euler", "implicit-euler", "symplectic-euler", "implicit-midpoint"})
    j.trajectory("energy", fmt::format("energy_blob_{}", m),
                 {"--problem", "rotating-field", "--set", "points=32", "--set", "radius=0.25",
                  "--integrator", m, "--dt", "0.1", "--t-end", "12.5", "--every", "5"});
  for (const char* m : {"symplectic-euler", "velocity-verlet"})
    j.trajectory(
        "energy", fmt::format("energy_modified_{}", m),
        {"--problem", "rotating-field", "--integrator", m, "--dt", "0.5", "--t-end", "50"});
}

// The cloth page: the explicit methods on the undamped cloth, the blow-up as it happens, large
// implicit steps and their numerical damping, the falling cloth, constraint projection, and
// the CG iterations of the implicit step.
void cloth_jobs(JobList& j) {
  // Every 50th step (10 ms), explicit Euler, which diverges within 0.1 s, every 5th.
  const std::string undamped_end = j.quick() ? "0.5" : "1.5";
  for (const char* m : {"explicit-euler", "midpoint", "heun", "symplectic-euler"})
    j.trajectory(
        "cloth", fmt::format("cloth_undamped_{}", m),
        {"--problem", "cloth", "--set", "kd=0", "--integrator", m, "--dt", "0.0002", "--t-end",
         undamped_end, "--every", std::string(m) == "explicit-euler" ? "5" : "50"});
  // Symplectic Euler at 2.5 times its limit with the default dampers: every step to the end.
  j.trajectory(
      "cloth", "cloth_blowup",
      {"--problem", "cloth", "--integrator", "symplectic-euler", "--dt", "0.002", "--t-end", "1"});
  for (const auto& [m, dt, every] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"symplectic-euler", "0.0005", "500"},
           {"implicit-euler-cg", "0.01", "25"},
           {"baraff-witkin", "0.01", "25"}})
    // The page counts the implicit methods' CG iterations: their Jacobi CG, not the default
    // direct solver.
    j.trajectory("cloth", fmt::format("cloth_hang_{}", m),
                 join({"--problem", "cloth", "--integrator", m, "--dt", dt, "--t-end", "1",
                       "--every", every},
                      m == "symplectic-euler" ? Args{} : Args{"--opt", "solver=jacobi"}));
  // Numerical damping: the undamped cloth, so that every loss of energy is the method's.
  const std::string damping_end = j.quick() ? "0.5" : "2";
  for (const auto& [m, dt, every] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"symplectic-euler", "0.0005", "20"},
           {"implicit-euler-cg", "0.001", "10"},
           {"implicit-euler-cg", "0.01", "1"}})
    j.trajectory("cloth", fmt::format("cloth_damping_{}_{}", m, dt),
                 {"--problem", "cloth", "--set", "kd=0", "--integrator", m, "--dt", dt, "--t-end",
                  damping_end, "--every", every});
  for (const auto& [m, dt, every] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"velocity-verlet", "0.0005", "500"},
           {"verlet-constrained", "0.0005", "500"},
           {"implicit-euler-cg", "0.002", "125"}})
    j.trajectory("cloth", fmt::format("cloth_fall_{}", m),
                 {"--problem", "cloth", "--set", "pinned=none", "--set", "obstacle=sphere",
                  "--integrator", m, "--dt", dt, "--t-end", "1", "--every", every});
  j.sweep("cloth", "cloth_constraints",
          {"energy", "--problem", "cloth", "--integrator", "verlet-constrained"});
  // CG iterations against h omega_max: h at the default stiffness, the stiffness at h = 0.01
  // (all three ks scaled together, as the stability study does), and the notes' K without the
  // definiteness fix.
  const Args cg = {"--problem",         "cloth", "--set",        "kd=0", "--integrator",
                   "implicit-euler-cg", "--opt", "solver=jacobi"};
  for (const char* dt : {"0.002", "0.01", "0.05"})
    j.summary("cloth", fmt::format("cloth_cg_h{}", dt), join(cg, {"--dt", dt, "--t-end", "0.4"}));
  for (const auto& [ks, shear, bend] :
       std::vector<std::tuple<std::string, std::string, std::string>>{{"1000", "100", "10"},
                                                                      {"30000", "3000", "300"}})
    j.summary("cloth", fmt::format("cloth_cg_ks{}", ks),
              join(cg, {"--set", "ks_structural=" + ks, "--set", "ks_shear=" + shear, "--set",
                        "ks_bend=" + bend, "--dt", "0.01", "--t-end", "0.4"}));
  for (const char* dt : {"0.01", "0.05"})
    j.summary("cloth", fmt::format("cloth_cg_indefinite_h{}", dt),
              join(cg, {"--opt", "definite=false", "--dt", dt, "--t-end", "0.4"}));
}

// The soft-body page: the default block's tet mesh with its geometry (the cut, the anchored
// surface), the stability study's limits of the lecture's three methods, and the block dropped
// tumbling onto the floor. The drop's steps are computed from the limit, not typed in. h_rest
// is the stability study's prediction for symplectic Euler on the default body
// (oscillator_limit(zeta) / omega_max of its fastest mode, Spectra: the "theory" of its row with
// the default dampers). On the floor a vertex of mass m gains the penalty spring k_contact, which
// raises the top of the spectrum by at most k_contact / m (Weyl's inequality), so that the limit
// in contact is h_contact = 1 / sqrt(1 / h_rest^2 + k_contact / (4 m_min)). The runs: explicit
// Euler and symplectic Euler at the step T / N just below h_rest / 2 (N a multiple of ten): past
// explicit Euler's limit, and inside symplectic Euler's at rest but not in contact; symplectic
// Euler just below h_contact / 2; implicit Euler with CG at ten times that step.
struct DropSteps {
  long rest = 0, contact = 0;  // N for the run's T
};
DropSteps softbody_drop_steps(double t_end) {
  static const auto limits = [] {
    const auto body = problem_from_flags("softbody", {});
    const double h_rest = predicted_step_limit("symplectic-euler", fastest_mode(*body)).value();
    const auto& network = dynamic_cast<const SpringNetwork&>(*body);
    const double h_contact =
        1.0 / std::sqrt(1.0 / (h_rest * h_rest) +
                        body->parameters().real("k_contact") / (4.0 * network.masses().minCoeff()));
    return std::pair(h_rest, h_contact);
  }();
  auto steps = [t_end](double h) { return 10 * static_cast<long>(std::ceil(t_end / (5.0 * h))); };
  return {steps(limits.first), steps(limits.second)};
}

void softbody_jobs(JobList& j) {
  j.json(
      "softbody", "softbody_mesh",
      {"mesh", "--set", "shape=box", "--set", "scale=0.1", "--set", "spacing=0.35", "--geometry"});
  j.sweep("softbody", "softbody_stability",
          {"stability", "--test", "softbody", "--integrator", "explicit-euler", "--integrator",
           "symplectic-euler", "--integrator", "implicit-euler-cg"});
  const double t_end = 1.0;
  const DropSteps n = softbody_drop_steps(t_end);
  const Args drop = {
      "--problem",      "softbody", "--set", "pinned=none", "--set",
      "obstacle=plane", "--set",    "wy=3",  "--t-end",     fmt::format("{}", t_end)};
  // About 80 frames a run.
  for (const auto& [name, m, steps] : std::vector<std::tuple<std::string, std::string, long>>{
           {"explicit-euler", "explicit-euler", n.rest},
           {"symplectic-euler_rest", "symplectic-euler", n.rest},
           {"symplectic-euler", "symplectic-euler", n.contact},
           {"implicit-euler-cg", "implicit-euler-cg", n.contact / 10}})
    j.trajectory_with_surface("softbody", fmt::format("softbody_drop_{}", name),
                              join(drop, {"--integrator", m, "--steps", fmt::format("{}", steps),
                                          "--every", fmt::format("{}", std::max(steps / 80, 1L))}));
}

// The collisions page: collide's rows (naive against consistent on its scenes, --quick meshes)
// and the slab's cut at the naive run's deepest penetration, both responses' forces on it.
// --quick report: the pressed block's rows only (about 9 s of processor time, nearly all CVODE;
// the slab's rows cost 75 s, its CVODE runs) and the cut, which runs the slab with velocity
// Verlet alone (under a second).
void collisions_jobs(JobList& j) {
  Args args = {"collide", "--quick"};
  if (j.quick()) args.insert(args.end(), {"--scene", "press"});
  j.json_with_file("collisions", "collide", args, "--cut", "collide_cut.json");
}

}  // namespace

std::vector<Job> report_jobs(bool quick, const fs::path& data) {
  JobList j(quick, data);
  convergence_jobs(j);
  stability_jobs(j);
  energy_jobs(j);
  cloth_jobs(j);
  softbody_jobs(j);
  collisions_jobs(j);
  return j.take();
}

std::string job_command(const Job& job) {
  return fmt::format("odestudy {}{}", fmt::join(job.args, " "),
                     job.output.empty() ? "" : " > " + job.output);
}

nlohmann::json jobs_manifest(bool quick) {
  nlohmann::json list = nlohmann::json::array();
  for (const Job& job : report_jobs(quick, fs::path()))
    list.push_back({{"part", job.part},
                    {"output", job.output},
                    {"args", job.args},
                    {"command", job_command(job)}});
  return list;
}

}  // namespace odestudy::app
