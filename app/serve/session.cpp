#include "app/serve/session.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "app/common.hpp"
#include "odestudy/integrators/registry.hpp"

namespace odestudy::serve {

using app::UsageError;
using Clock = std::chrono::steady_clock;

namespace {

// Caps on the controls that have no command-line flag.
constexpr long kMaxSubsteps = 100000;
constexpr double kMaxFps = 240.0;
// In real-time mode a frame spends at most this fraction of its interval stepping.
constexpr double kComputeBudget = 0.7;
// The windows over which the frame rate and the time ratios are measured.
constexpr auto kWindow = std::chrono::seconds(1);
// A paused or stopped session still sends a frame this often (the page sees it is alive).
constexpr auto kHeartbeat = std::chrono::seconds(1);

const std::vector<std::string>& control_keys() {
  static const std::vector<std::string> keys = {"problem", "set",      "integrator", "opt",
                                                "dt",      "substeps", "realtime",   "fps",
                                                "paused",  "step",     "reset",      "drag"};
  return keys;
}

// Problems whose size the server caps before building them: particles = value^exponent of
// one parameter (the cloth's n x n grid). Others are checked after building.
struct SizeParameter {
  std::string_view problem, parameter;
  int exponent;
};
constexpr SizeParameter kSizeParameters[] = {{"cloth", "n", 2}};

double seconds(Clock::duration d) {
  return std::chrono::duration<double>(d).count();
}

// Writes data as base64 (RFC 4648, with padding) into out, whose capacity is kept from frame to
// frame.
void base64(const unsigned char* data, std::size_t size, std::string& out) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  out.clear();
  out.reserve((size + 2) / 3 * 4);
  for (std::size_t i = 0; i < size; i += 3) {
    const std::uint32_t b0 = data[i];
    const std::uint32_t b1 = i + 1 < size ? data[i + 1] : 0;
    const std::uint32_t b2 = i + 2 < size ? data[i + 2] : 0;
    const std::uint32_t w = (b0 << 16) | (b1 << 8) | b2;
    out += kAlphabet[(w >> 18) & 63];
    out += kAlphabet[(w >> 12) & 63];
    out += i + 1 < size ? kAlphabet[(w >> 6) & 63] : '=';
    out += i + 2 < size ? kAlphabet[w & 63] : '=';
  }
}

// The positions x (particle-major) as base64 of little-endian float32 into out (floats: the
// conversion's buffer; both keep their capacity from frame to frame).
void positions_base64(CRef x, std::vector<float>& floats, std::string& out) {
  floats.resize(static_cast<std::size_t>(x.size()));
  for (Eigen::Index i = 0; i < x.size(); ++i)
    floats[static_cast<std::size_t>(i)] = static_cast<float>(x[i]);
  static_assert(std::endian::native == std::endian::little, "frames send little-endian float32");
  base64(reinterpret_cast<const unsigned char*>(floats.data()), floats.size() * sizeof(float), out);
}

nlohmann::json optional_json(const std::optional<double>& v) {
  return app::json_number(v);
}

std::vector<std::string> assignments(const std::map<std::string, std::string>& values) {
  std::vector<std::string> a;
  for (const auto& [k, v] : values) a.push_back(k + "=" + v);
  return a;
}

// Merges {name: value} into values (null erases: back to the default).
void merge(const std::string& flag, const nlohmann::json& object,
           std::map<std::string, std::string>& values) {
  if (!object.is_object())
    throw UsageError(fmt::format("{}: invalid value '{}'; accepted: an object {{\"name\": value}}",
                                 flag, control_text(object)));
  for (const auto& [k, v] : object.items()) {
    if (v.is_null()) {
      values.erase(k);
    } else {
      values[k] = control_text(v);
    }
  }
}

// `name` (problem, integrator) chooses afresh: its values start from the defaults and take
// the given `values` (set, opt); `values` alone merge into the current ones. True if either
// was given.
bool choose(const nlohmann::json& c, const char* name, const char* values, std::string& chosen,
            std::map<std::string, std::string>& assigned) {
  const bool named = c.contains(name), valued = c.contains(values);
  if (named) {
    chosen = control_text(c[name]);
    assigned.clear();
  }
  if (valued) merge(std::string("--") + values, c[values], assigned);
  return named || valued;
}

double parse_control(const std::string& key, const nlohmann::json& v, const ParameterSpec& spec) {
  return app::parse_flag(key, control_text(v), spec);
}

// The server's cap on a size parameter, checked before the problem is built: a value the
// command line accepts but the cap does not is refused with the command line's message for
// the narrowed range.
void check_size(const Setup& s, const Limits& limits) {
  const ProblemEntry* entry = find_problem(s.problem);
  if (entry == nullptr) return;  // problem_from_flags names it
  for (const SizeParameter& size : kSizeParameters) {
    if (size.problem != s.problem) continue;
    const auto value = s.set.find(std::string(size.parameter));
    if (value == s.set.end()) continue;
    for (ParameterSpec spec : entry->parameters) {
      if (spec.name != size.parameter) continue;
      Parameters as_typed({spec});
      try {
        as_typed.set(spec.name, value->second);
      } catch (const InvalidParameter&) {
        return;  // problem_from_flags gives the command line's message
      }
      spec.upper = std::min(
          spec.upper,
          std::floor(std::pow(static_cast<double>(limits.max_particles), 1.0 / size.exponent) +
                     1e-9));
      Parameters capped({spec});
      try {
        capped.set(spec.name, value->second);
      } catch (const InvalidParameter& e) {
        throw UsageError(fmt::format("--set ({}): {} (the server's cap of {} particles)", s.problem,
                                     e.what(), limits.max_particles));
      }
    }
  }
}

std::unique_ptr<Problem> build_problem(const Setup& s, const Limits& limits) {
  check_size(s, limits);
  auto p = app::problem_from_flags(s.problem, assignments(s.set));
  if (auto why = not_particles(*p))
    throw UsageError(fmt::format("--problem: {}; the server simulates particle systems", *why));
  const Eigen::Index particles = p->mechanical()->dofs() / 3;
  if (particles > limits.max_particles)
    throw UsageError(fmt::format("--set ({}): {} particles exceed the server's cap of {}",
                                 s.problem, particles, limits.max_particles));
  return p;
}

}  // namespace

std::string control_text(const nlohmann::json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_number_integer()) return fmt::format("{}", v.get<long long>());
  if (v.is_number_unsigned()) return fmt::format("{}", v.get<unsigned long long>());
  if (v.is_number_float()) return fmt::format("{}", v.get<double>());
  return v.dump();
}

// What one control changes, prepared (built and validated) by the caller's thread.
struct Session::Change {
  // A new setup: the problem (with its facts) and/or the integrator, or only h.
  std::unique_ptr<DragProblem> problem;
  std::shared_ptr<const Problem> reference;  // a second instance for checks by later controls
  std::shared_ptr<const Scene> scene;
  FastestMode mode;
  std::unique_ptr<Integrator> integrator;
  std::optional<double> h;
  nlohmann::json scene_event;  // the scene to publish (setup, geometry, limits), when changed
  std::optional<double> h_max;
  std::string integrator_name;

  std::optional<long> substeps, steps;
  std::optional<bool> realtime, paused;
  std::optional<double> fps;
  bool reset = false;
  std::optional<std::optional<DragProblem::Drag>> drag;  // set, or let go
};

// The thread's own state.
struct Session::Simulation {
  std::unique_ptr<DragProblem> problem;
  std::unique_ptr<Integrator> integrator;
  std::string integrator_name;
  double h = 0.0;
  double omega = 0.0;
  std::optional<double> h_max;
  std::optional<SteppedRun> run;
  // The run that diverged or failed, until reset, and what it ran with.
  std::optional<RunResult> stopped;
  std::string stopped_integrator;
  double stopped_h = 0.0;

  long substeps = 10;
  bool realtime = true, paused = false;
  double fps = 60.0;
  long pending_steps = 0;
  long scene = 0;

  // The last finite state shown: positions (base64, and the float32 they encode), energy, time
  // and step.
  std::string positions;
  std::vector<float> positions_f32;
  std::optional<double> energy, energy0, penetration;
  double t = 0.0;
  long step = 0;

  // Real-time mode: simulated time follows anchor_t + (now - anchor_wall).
  bool anchored = false;
  Clock::time_point anchor_wall;
  double anchor_t = 0.0;
  double cost_per_step = 0.0;  // seconds, smoothed over frames

  // The last frame's steps and their cost.
  long frame_steps = 0;
  EvalCounters frame_evals;
  StepStats frame_stats;
  double frame_compute = 0.0;

  // One sample per frame over kWindow: wall clock, t, accumulated compute seconds.
  struct Sample {
    Clock::time_point wall;
    double t, compute;
  };
  std::deque<Sample> samples;
  double compute = 0.0;
  long frames = 0;

  void show(const Vec& y, double at, long k) {
    positions_base64(y.head(problem->dofs()), positions_f32, positions);
    energy = problem->energy(y);
    penetration = problem->penetration(y);
    t = at;
    step = k;
  }

  void restart(Vec y, double t0, long k0) {
    run.reset();
    run.emplace(*problem, *integrator, t0, h, std::move(y), RunSpec{}.blowup_factor, k0);
    anchored = false;
  }

  void reset() {
    stopped.reset();
    const Vec y0 = problem->initial_state();
    show(y0, 0.0, 0);
    energy0 = energy;
    samples.clear();
    restart(y0, 0.0, 0);
  }

  // Applies a prepared change; returns the scene event to publish, or null.
  nlohmann::json apply(Change& c) {
    const bool new_problem = c.problem != nullptr;
    const bool new_setup = new_problem || c.integrator || c.h;
    // A new setup goes on from the current state (a stopped run has none).
    struct From {
      Vec y;
      double t;
      long step;
    };
    std::optional<From> from;
    if (run && new_setup) from = From{run->y(), run->t(), run->step()};
    if (c.problem) {
      if (from && from->y.size() != c.problem->initial_state().size()) from.reset();
      run.reset();
      problem = std::move(c.problem);
      omega = c.mode.omega;
    }
    if (c.integrator) {
      run.reset();
      integrator = std::move(c.integrator);
      integrator_name = c.integrator_name;
    }
    if (c.h) h = *c.h;
    if (!c.scene_event.is_null()) h_max = c.h_max;
    if (from) {
      restart(std::move(from->y), from->t, from->step);
      show(run->y(), run->t(), run->step());
      if (new_problem) energy0 = energy;  // the new problem's energy at the change
    } else if (new_problem) {
      reset();  // a first problem, one of another size, or a new one after a stopped run
    }
    if (c.substeps) substeps = *c.substeps;
    if (c.fps) fps = *c.fps;
    if (c.realtime) {
      realtime = *c.realtime;
      anchored = false;
    }
    if (c.paused) {
      paused = *c.paused;
      anchored = false;
    }
    if (c.steps) pending_steps += *c.steps;
    if (c.reset) reset();
    if (c.drag) {
      if (*c.drag) {
        DragProblem::Drag d = **c.drag;
        d.stiffness = problem->drag_stiffness(d.particle, omega > 0.0 ? omega : 2.0 / h);
        problem->set_drag(d);
      } else {
        problem->release();
      }
    }
    if (c.scene_event.is_null()) return {};
    nlohmann::json event = c.scene_event;
    event["scene"] = ++scene;
    return event;
  }

  // How many steps this frame takes (due: the frame's time has come).
  long steps_for_frame(Clock::time_point now, double interval, bool due) {
    if (stopped || !run) return 0;
    if (paused) return std::exchange(pending_steps, 0);
    if (!due) return 0;
    if (!realtime) return substeps;
    const auto frame =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(interval));
    if (!anchored) {
      anchored = true;
      anchor_wall = now - frame;
      anchor_t = run->t();
    }
    // Steps that bring t to the wall clock, within the frame's compute budget; a lag beyond the
    // budget is dropped (slow motion, shown as wall time per simulated second > 1).
    const double behind = anchor_t + seconds(now - anchor_wall) - run->t();
    const double want = std::clamp(std::floor(behind / h + 1e-9), 0.0, double(kMaxSubsteps));
    const double budget = cost_per_step > 0.0
                              ? std::clamp(std::floor(kComputeBudget * interval / cost_per_step),
                                           1.0, double(kMaxSubsteps))
                              : want;
    if (want > budget) {
      anchor_wall = now;
      anchor_t = run->t() + budget * h;
    }
    return static_cast<long>(std::min(want, budget));
  }

  void advance(long steps) {
    frame_steps = 0;
    frame_evals = {};
    frame_stats = {};
    frame_compute = 0.0;
    if (steps <= 0 || !run) return;
    const EvalCounters evals = problem->counters();
    const StepStats stats = run->progress().totals;
    const long done = run->progress().steps_done;
    const auto start = Clock::now();
    run->advance(steps);
    frame_compute = seconds(Clock::now() - start);
    compute += frame_compute;
    frame_steps = run->progress().steps_done - done;
    frame_evals.rhs = problem->counters().rhs - evals.rhs;
    frame_evals.jacobian = problem->counters().jacobian - evals.jacobian;
    const StepStats& now = run->progress().totals;
    frame_stats.newton_iterations = now.newton_iterations - stats.newton_iterations;
    frame_stats.linear_iterations = now.linear_iterations - stats.linear_iterations;
    frame_stats.factorizations = now.factorizations - stats.factorizations;
    if (frame_steps > 0) {
      const double c = frame_compute / static_cast<double>(frame_steps);
      cost_per_step = cost_per_step > 0.0 ? 0.8 * cost_per_step + 0.2 * c : c;
    }
    if (run->stopped()) {
      // The last finite frame stays on screen.
      stopped = run->progress();
      stopped_integrator = integrator_name;
      stopped_h = h;
      run.reset();
    } else {
      show(run->y(), run->t(), run->step());
    }
  }

  // A run that cannot go on for a reason outside the numerics (an exception of the setup).
  void fail(const std::string& why) {
    RunResult r;
    r.status = RunStatus::failed;
    r.message = why;
    stopped = r;
    stopped_integrator = integrator_name;
    stopped_h = h;
    run.reset();
  }

  // The frame as an SSE event into text: its JSON with the positions spliced in after the
  // dump (base64 needs no escaping; nlohmann's dump scanned the 16 KB of the 32 x 32 cloth's
  // positions character by character for it), so the key comes last in the object.
  void frame(Clock::time_point now, std::string& text) {
    ++frames;
    samples.push_back({now, t, compute});
    while (samples.size() > 2 && now - samples.front().wall > kWindow) samples.pop_front();
    const Sample& first = samples.front();
    const double span = t - first.t, wall = seconds(now - first.wall);
    const double per_step = frame_steps > 0 ? 1.0 / static_cast<double>(frame_steps) : 0.0;
    nlohmann::json j = {
        {"scene", scene},
        {"seq", frames},
        {"t", t},
        {"step", step},
        {"h", h},
        {"integrator", integrator_name},
        {"status", stopped ? run_status_name(stopped->status) : "ok"},
        {"message", stopped ? stopped->message : ""},
        {"energy", optional_json(energy)},
        {"energy0", optional_json(energy0)},
        {"penetration", optional_json(penetration)},
        {"cost",
         {{"steps", frame_steps},
          {"rhs_per_step", static_cast<double>(frame_evals.rhs) * per_step},
          {"jacobians_per_step", static_cast<double>(frame_evals.jacobian) * per_step},
          {"newton_per_step", static_cast<double>(frame_stats.newton_iterations) * per_step},
          {"cg_per_step", static_cast<double>(frame_stats.linear_iterations) * per_step},
          {"factorizations_per_step", static_cast<double>(frame_stats.factorizations) * per_step},
          {"seconds_per_step", frame_compute * per_step}}},
        {"wall_per_sim_second", span > 0.0 ? nlohmann::json(wall / span) : nlohmann::json()},
        {"compute_per_sim_second",
         span > 0.0 ? nlohmann::json((compute - first.compute) / span) : nlohmann::json()},
        {"fps", wall > 0.0 ? nlohmann::json(static_cast<double>(samples.size() - 1) / wall)
                           : nlohmann::json()},
        {"realtime", realtime},
        {"paused", paused},
        {"substeps", substeps},
        {"h_max", optional_json(h_max)},
    };
    j["diverged_at"] =
        stopped && stopped->diverged_step
            ? nlohmann::json{{"step", *stopped->diverged_step}, {"t", stopped->diverged_t}}
            : nlohmann::json();
    j["stopped"] = stopped ? nlohmann::json{{"integrator", stopped_integrator}, {"h", stopped_h}}
                           : nlohmann::json();
    const auto& drag = problem->drag();
    j["drag"] =
        drag ? nlohmann::json{{"particle", drag->particle},
                              {"target", {drag->target.x(), drag->target.y(), drag->target.z()}}}
             : nlohmann::json();
    text = "event: frame\ndata: ";
    text += j.dump();
    text.pop_back();  // the object's '}'
    text += ",\"positions\":\"";
    text += positions;
    text += "\"}\n\n";
  }
};

Session::Session(const Limits& limits, const nlohmann::json& initial)
    : limits_(limits), sim_(std::make_unique<Simulation>()) {
  {
    std::lock_guard lock(control_mutex_);
    Setup next;
    auto change = prepare(initial.is_null() ? nlohmann::json::object() : initial, next);
    commit(*change, std::move(next));
    changes_.push_back(std::move(change));
  }
  thread_ = std::thread([this] { run(); });
}

Session::~Session() {
  stop();
}

void Session::stop() {
  {
    std::lock_guard lock(change_mutex_);
    stopping_ = true;
  }
  change_cv_.notify_all();
  if (thread_.joinable() && thread_.get_id() != std::this_thread::get_id()) thread_.join();
  {
    std::lock_guard lock(out_mutex_);
    ended_ = true;
  }
  out_cv_.notify_all();
}

nlohmann::json Session::control(const nlohmann::json& c) {
  std::lock_guard lock(control_mutex_);
  Setup next;
  auto change = prepare(c, next);
  commit(*change, std::move(next));
  {
    std::lock_guard q(change_mutex_);
    changes_.push_back(std::move(change));
  }
  change_cv_.notify_all();
  nlohmann::json j = {{"problem", setup_.problem},
                      {"set", setup_.set},
                      {"integrator", setup_.integrator},
                      {"opt", setup_.opt},
                      {"dt", setup_.dt}};
  return j;
}

std::unique_ptr<Session::Change> Session::prepare(const nlohmann::json& c, Setup& next) const {
  if (!c.is_object())
    throw UsageError(
        fmt::format("invalid request '{}'; accepted: a JSON object of controls", control_text(c)));
  for (const auto& [key, value] : c.items()) {
    const auto& keys = control_keys();
    if (key != "session" && std::find(keys.begin(), keys.end(), key) == keys.end())
      throw UsageError(
          fmt::format("unknown control '{}'; accepted: {}", key, fmt::join(keys, ", ")));
  }
  const bool first = scene_ == nullptr;
  auto change = std::make_unique<Change>();
  next = setup_;
  const bool new_problem = choose(c, "problem", "set", next.problem, next.set) || first;
  const bool new_integrator =
      choose(c, "integrator", "opt", next.integrator, next.opt) || new_problem;
  bool new_h = first;
  if (c.contains("dt")) {
    next.dt = control_text(c["dt"]);
    new_h = true;
  }

  std::shared_ptr<const Problem> reference = reference_;
  if (new_problem) {
    reference = build_problem(next, limits_);
    change->problem = std::make_unique<DragProblem>(build_problem(next, limits_));
    change->reference = reference;
    change->mode = fastest_mode(*reference);
    change->scene = std::make_shared<const Scene>(describe(*reference));
  }
  const IntegratorEntry& entry = app::integrator_from_flag(next.integrator);
  const Parameters options = app::integrator_options(entry, assignments(next.opt), "", "");
  if (new_integrator) {
    change->integrator = entry.make(options);
    if (auto why = change->integrator->not_applicable(*reference))
      throw UsageError(fmt::format("--integrator: {} does not apply to {}: {}", entry.info.name,
                                   reference->name(), *why));
    change->integrator_name = entry.info.name;
  }
  const double h = app::parse_flag("--dt", next.dt, ParameterSpec::positive("dt", 1, ""));
  if (new_h) change->h = h;

  if (c.contains("substeps"))
    change->substeps = static_cast<long>(parse_control(
        "substeps", c["substeps"], ParameterSpec::integer("substeps", 10, 1, kMaxSubsteps, "")));
  if (c.contains("step")) {
    change->steps = static_cast<long>(
        parse_control("step", c["step"], ParameterSpec::integer("step", 1, 1, kMaxSubsteps, "")));
    change->paused = true;
  }
  if (c.contains("fps"))
    change->fps =
        parse_control("fps", c["fps"], ParameterSpec::real("fps", 60, 1, kMaxFps, false, ""));
  for (const char* key : {"realtime", "paused", "reset"}) {
    if (!c.contains(key)) continue;
    const bool on = parse_control(key, c[key], ParameterSpec::flag(key, false, "")) != 0.0;
    if (std::string_view(key) == "realtime") change->realtime = on;
    if (std::string_view(key) == "paused" && !change->steps) change->paused = on;
    if (std::string_view(key) == "reset") change->reset = on;
  }
  if (c.contains("drag")) {
    const nlohmann::json& d = c["drag"];
    if (d.is_null()) {
      change->drag.emplace(std::nullopt);
    } else {
      if (!d.is_object() || !d.contains("particle") || !d.contains("target"))
        throw UsageError(
            fmt::format("drag: invalid value '{}'; accepted: null or {{\"particle\": i, "
                        "\"target\": [x, y, z]}}",
                        control_text(d)));
      const Scene& scene = change->scene ? *change->scene : *scene_;
      const auto particle = static_cast<Eigen::Index>(parse_control(
          "drag.particle", d["particle"],
          ParameterSpec::integer("particle", 0, 0, static_cast<long>(scene.particles) - 1, "")));
      if (std::binary_search(scene.pinned.begin(), scene.pinned.end(), static_cast<int>(particle)))
        throw UsageError(fmt::format(
            "drag.particle: particle {} is pinned (inverse mass 0); accepted: a free particle",
            particle));
      const nlohmann::json& target = d["target"];
      DragProblem::Drag drag;
      drag.particle = particle;
      bool ok = target.is_array() && target.size() == 3;
      for (std::size_t i = 0; ok && i < 3; ++i) {
        ok = target[i].is_number() && std::isfinite(target[i].get<double>());
        if (ok) drag.target[static_cast<Eigen::Index>(i)] = target[i].get<double>();
      }
      if (!ok)
        throw UsageError(
            fmt::format("drag.target: invalid value '{}'; accepted: [x, y, z], three "
                        "finite numbers",
                        control_text(target)));
      change->drag.emplace(drag);
    }
  }

  if (new_problem || new_integrator || new_h) {
    // The scene event: the setup with every value, the geometry, the fastest mode and the
    // predicted limit of every integrator on it.
    const FastestMode& mode = new_problem ? change->mode : mode_;
    nlohmann::json limits = nlohmann::json::object();
    for (const auto& e : integrator_registry())
      limits[e.info.name] = prediction_json(predicted_step_limit(e.info.name, mode));
    const StepLimitPrediction current = predicted_step_limit(next.integrator, mode);
    change->h_max = current.h_max;
    const Scene& scene = change->scene ? *change->scene : *scene_;
    change->scene_event = {
        {"problem", next.problem},
        {"set", app::parameters_json(reference->parameters())},
        {"integrator", next.integrator},
        {"opt", app::parameters_json(options)},
        {"dt", h},
        {"geometry", scene_json(scene)},
        {"mode",
         {{"omega_max", mode.omega},
          {"damping_rate", mode.damping_rate},
          {"zeta_max", mode.damping_ratio()},
          {"method", mode.method}}},
        {"h_max", optional_json(current.h_max)},
        {"h_max_unconditional", current.unconditional},
        {"h_max_basis", current.basis},
        {"limits", limits},
        {"limits_info", {{"max_particles", limits_.max_particles}}},
    };
  }
  return change;
}

void Session::commit(const Change& change, Setup next) {
  setup_ = std::move(next);
  if (change.scene) {
    scene_ = change.scene;
    reference_ = change.reference;
    mode_ = change.mode;
  }
}

void Session::publish_scene(const nlohmann::json& event) {
  std::string text = "event: scene\ndata: " + event.dump() + "\n\n";
  {
    std::lock_guard lock(out_mutex_);
    scene_event_.swap(text);
    ++scene_seq_;
    sent_frame_ = frame_seq_;  // a frame of the old scene is not sent after the new scene
  }
  out_cv_.notify_all();
}

void Session::publish_frame(std::string& text) {
  {
    std::lock_guard lock(out_mutex_);
    frame_event_.swap(text);  // text keeps the older buffer for the next frame
    ++frame_seq_;
  }
  out_cv_.notify_all();
}

void Session::run() {
  Simulation& s = *sim_;
  auto next_frame = Clock::now();
  auto last_publish = Clock::time_point{};
  std::string frame_text;
  for (;;) {
    std::deque<std::unique_ptr<Change>> batch;
    {
      std::unique_lock lock(change_mutex_);
      change_cv_.wait_until(lock, next_frame, [&] { return stopping_ || !changes_.empty(); });
      if (stopping_) return;
      batch.swap(changes_);
    }
    const auto now = Clock::now();
    const double interval = 1.0 / s.fps;
    const bool due = now >= next_frame;
    try {
      for (auto& c : batch) {
        const nlohmann::json scene = s.apply(*c);
        if (!scene.is_null()) publish_scene(scene);
      }
      s.advance(s.steps_for_frame(now, interval, due));
    } catch (const std::exception& e) {
      s.fail(fmt::format("the session's setup failed: {}", e.what()));
    }
    if (due) {
      next_frame +=
          std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(interval));
      if (next_frame < now) next_frame = now;  // behind: no burst of frames to catch up
    }
    if (s.frame_steps > 0 || !batch.empty() || now - last_publish >= kHeartbeat) {
      s.frame(now, frame_text);
      publish_frame(frame_text);
      last_publish = now;
    }
  }
}

bool Session::attach_stream() {
  std::lock_guard lock(out_mutex_);
  if (attached_ || ended_) return false;
  attached_ = true;
  // A new stream starts with the current scene.
  sent_scene_ = 0;
  sent_frame_ = 0;
  return true;
}

bool Session::stream_attached() const {
  std::lock_guard lock(out_mutex_);
  return attached_;
}

std::optional<std::string> Session::next_events(std::chrono::milliseconds timeout) {
  std::unique_lock lock(out_mutex_);
  out_cv_.wait_for(lock, timeout,
                   [&] { return ended_ || scene_seq_ > sent_scene_ || frame_seq_ > sent_frame_; });
  if (ended_) return std::nullopt;
  std::string text;
  if (scene_seq_ > sent_scene_) {
    text += scene_event_;
    sent_scene_ = scene_seq_;
  }
  if (frame_seq_ > sent_frame_) {
    text += frame_event_;
    sent_frame_ = frame_seq_;
  }
  return text;
}

}  // namespace odestudy::serve
