// odestudy serve: the drag wrapper (counted evaluations, force, stiffness and energy of the
// drag spring), the predicted h_max against the stability study's, and the HTTP surface with
// httplib's client against a server on a free port (sessions side by side, a stream closed
// mid-way, malformed and over-cap requests, out-of-range values with the command line's own
// message, a diverged run that stays diverged without NaN).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "app/common.hpp"
#include "app/serve/drag.hpp"
#include "app/serve/scene.hpp"
#include "app/serve/server.hpp"
#include "cli_run.hpp"
#include "odestudy/analysis/driver.hpp"
#include "odestudy/analysis/spectrum.hpp"
#include "odestudy/analysis/stability.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/registry.hpp"
// After Eigen: httplib.h brings <resolv.h>, whose macro _res breaks Eigen's headers.
#include <httplib.h>

namespace odestudy {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

std::unique_ptr<serve::DragProblem> dragged_cloth(int n) {
  return std::make_unique<serve::DragProblem>(make_problem("cloth", {"n=" + std::to_string(n)}));
}

// ---------------------------------------------------------------------------------------------
// The drag wrapper.

TEST(ServeDrag, RefusesWhatIsNotParticlesIn3d) {
  EXPECT_TRUE(serve::not_particles(*make_problem("exponential-decay")).has_value());
  EXPECT_TRUE(serve::not_particles(*make_problem("rotating-field")).has_value());
  EXPECT_FALSE(serve::not_particles(*make_problem("damped-spring")).has_value());
  EXPECT_FALSE(serve::not_particles(*make_problem("cloth")).has_value());
  EXPECT_THROW(serve::DragProblem(make_problem("rotating-field")), std::invalid_argument);
}

TEST(ServeDrag, AddsTheSpringForceStiffnessAndEnergyOnTheDraggedParticleOnly) {
  auto p = dragged_cloth(5);
  const MechanicalSystem& inner = *p->inner().mechanical();
  const Eigen::Index n = p->dofs();
  Vec y = p->initial_state();
  y.head(n) += 0.01 * Vec::LinSpaced(n, -1.0, 1.0);  // a stressed state
  y.tail(n) = 0.1 * Vec::LinSpaced(n, 1.0, -1.0);
  const Vec x = y.head(n), v = y.tail(n);
  serve::DragProblem::Drag d;
  d.particle = 7;
  d.target = Vec3(0.3, -0.2, 0.4);
  d.stiffness = 250.0;
  p->set_drag(d);
  const Vec3 stretch = x.segment<3>(21) - d.target;

  Vec f(n), f_inner(n);
  p->force(0.0, x, v, f);
  inner.force(0.0, x, v, f_inner);
  Vec expected = f_inner;
  expected.segment<3>(21) -= d.stiffness * stretch;
  // The wrapper subtracts the same product from the same inner force: equal to the last bit.
  EXPECT_EQ((f - expected).lpNorm<Eigen::Infinity>(), 0.0);

  for (Stiffness kind : {Stiffness::exact, Stiffness::spring, Stiffness::spring_definite}) {
    SpMat K, expected_K;
    ASSERT_TRUE(p->force_jacobians(0.0, x, v, &K, nullptr, kind));
    ASSERT_TRUE(inner.force_jacobians(0.0, x, v, &expected_K, nullptr, kind));
    for (Eigen::Index a = 21; a < 24; ++a) expected_K.coeffRef(a, a) -= d.stiffness;
    EXPECT_EQ((Eigen::MatrixXd(K) - Eigen::MatrixXd(expected_K)).lpNorm<Eigen::Infinity>(), 0.0)
        << static_cast<int>(kind);
    // Matrix-free K q agrees with the assembled one (the cloth's kernel sums in another order).
    const Vec q = Vec::LinSpaced(n, 0.5, -2.0);
    Vec Kq(n);
    p->apply_stiffness(0.0, x, v, kind, q, Kq);
    const Vec assembled = K * q;
    EXPECT_LE((Kq - assembled).lpNorm<Eigen::Infinity>(),
              1e-12 * assembled.lpNorm<Eigen::Infinity>());
  }
  // V_drag = k |x_p - X|^2 / 2 on top of the inner energy, to the rounding of the sum.
  EXPECT_NEAR(*p->energy(y) - *p->inner().energy(y), 0.5 * d.stiffness * stretch.squaredNorm(),
              4e-16 * std::abs(*p->energy(y)));
  p->release();
  p->force(0.0, x, v, f);
  EXPECT_EQ((f - f_inner).lpNorm<Eigen::Infinity>(), 0.0);
}

TEST(ServeDrag, EvaluationsAreCountedOnceByTheWrapper) {
  auto p = dragged_cloth(4);
  serve::DragProblem::Drag d;
  d.particle = 1;
  d.stiffness = 10.0;
  p->set_drag(d);
  for (const auto& [method, per_step] :
       std::vector<std::pair<std::string, long>>{{"rk4", 4}, {"symplectic-euler", 1}}) {
    auto integrator = make_integrator(method);
    const RunResult r = integrate(*p, *integrator, RunSpec{0.0, 0.01, 10});
    ASSERT_EQ(r.status, RunStatus::ok);
    EXPECT_EQ(r.evals.rhs, 10 * per_step) << method;
  }
  // The implicit method's Jacobians: one per step, as on the inner problem.
  auto cg = make_integrator("implicit-euler-cg");
  const RunResult on_wrapper = integrate(*p, *cg, RunSpec{0.0, 0.01, 10});
  p->release();
  auto bare = make_problem("cloth", {"n=4"});
  const RunResult on_inner = integrate(*bare, *cg, RunSpec{0.0, 0.01, 10});
  EXPECT_EQ(on_wrapper.evals.jacobian, on_inner.evals.jacobian);
  EXPECT_EQ(on_wrapper.evals.rhs, on_inner.evals.rhs);
}

TEST(ServeDrag, DragStiffnessRaisesOmegaMaxByAtMostWeylsBound) {
  auto p = dragged_cloth(8);
  const FastestMode free = fastest_mode(p->inner());
  for (Eigen::Index particle : {0, 27, 40}) {
    serve::DragProblem::Drag d;
    d.particle = particle;
    d.target = p->initial_state().segment<3>(3 * particle);
    d.stiffness = p->drag_stiffness(particle, free.omega);
    EXPECT_DOUBLE_EQ(d.stiffness * p->inverse_mass()[3 * particle], free.omega * free.omega / 64.0);
    p->set_drag(d);
    const FastestMode held = fastest_mode(*p);
    // omega'^2 <= omega^2 + k/m (Weyl), to the eigensolver's tolerance 1e-12.
    EXPECT_LE(held.omega, free.omega * std::sqrt(1.0 + 1.0 / 64.0) * (1.0 + 1e-10));
    EXPECT_GE(held.omega, free.omega * (1.0 - 1e-10));
  }
}

TEST(ServeScene, ClothGeometryAndPredictionAreTheStabilityStudys) {
  auto cloth = make_problem("cloth", {"n=6", "obstacle=sphere"});
  const serve::Scene s = serve::describe(*cloth);
  EXPECT_EQ(s.particles, 36);
  EXPECT_EQ(s.triangles.size(), 2u * 5 * 5 * 3);
  // Every spring of the grid is one coupled pair: 2 n (n-1) + 2 (n-1)^2 + 2 n (n-2).
  EXPECT_EQ(s.springs.size() / 2, 2u * 6 * 5 + 2u * 5 * 5 + 2u * 6 * 4);
  EXPECT_EQ(s.pinned, (std::vector<int>{30, 35}));
  EXPECT_EQ(s.obstacle["shape"], "sphere");
  EXPECT_EQ(s.obstacle["radius"], 0.3);

  // The prediction is the one the cloth study forms (largest_stable_step's `predicted`).
  const FastestMode mode = fastest_mode(*cloth);
  for (const char* method : {"symplectic-euler", "explicit-euler", "rk4", "verlet"}) {
    const serve::StepLimitPrediction ours = serve::predicted_step_limit(method, mode);
    const StepLimit study =
        largest_stable_step(*cloth, *find_integrator(method), StepLimitOptions{0.05, 10.0, 0.05});
    ASSERT_EQ(ours.h_max.has_value(), study.predicted.has_value()) << method;
    if (ours.h_max) {
      EXPECT_DOUBLE_EQ(*ours.h_max, *study.predicted) << method;
    }
  }
  EXPECT_TRUE(serve::predicted_step_limit("implicit-euler", mode).unconditional);
  EXPECT_FALSE(serve::predicted_step_limit("cvode-bdf", mode).h_max.has_value());
}

// ---------------------------------------------------------------------------------------------
// The HTTP surface.

// A server on a free port of 127.0.0.1, serving in a thread of its own.
class TestServer {
 public:
  explicit TestServer(serve::Limits limits = {},
                      std::chrono::milliseconds unclaimed_timeout = 10s) {
    serve::ServerOptions o;
    o.port = 0;
    o.web_dir = ODESTUDY_SOURCE_DIR "/web";
    o.limits = limits;
    o.unclaimed_timeout = unclaimed_timeout;
    o.log = false;
    server_ = std::make_unique<serve::Server>(o);
    port_ = server_->bind();
    thread_ = std::thread([this] { server_->run(); });
  }
  ~TestServer() {
    server_->stop();
    thread_.join();
  }
  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(10, 0);
    return c;
  }
  serve::Server& server() { return *server_; }

 private:
  std::unique_ptr<serve::Server> server_;
  int port_ = 0;
  std::thread thread_;
};

struct Reply {
  int status = 0;
  json body;
};

Reply post(const TestServer& s, const std::string& path, const std::string& body) {
  auto res = s.client().Post(path.c_str(), body, "application/json");
  if (!res) return {};
  return {res->status, json::parse(res->body)};
}

Reply post(const TestServer& s, const std::string& path, const json& body) {
  return post(s, path, body.dump());
}

std::string start_session(const TestServer& s, const json& initial = json::object()) {
  const Reply r = post(s, "/api/session", initial);
  EXPECT_EQ(r.status, 200) << r.body.dump();
  return r.body.value("session", "");
}

Reply control(const TestServer& s, const std::string& id, json c) {
  c["session"] = id;
  return post(s, "/api/control", c);
}

std::vector<float> decode_positions(const std::string& text) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : 63;
  };
  std::vector<unsigned char> bytes;
  for (std::size_t i = 0; i + 3 < text.size(); i += 4) {
    const int w = (value(text[i]) << 18) | (value(text[i + 1]) << 12) |
                  (text[i + 2] == '=' ? 0 : value(text[i + 2]) << 6) |
                  (text[i + 3] == '=' ? 0 : value(text[i + 3]));
    bytes.push_back(static_cast<unsigned char>(w >> 16));
    if (text[i + 2] != '=') bytes.push_back(static_cast<unsigned char>(w >> 8));
    if (text[i + 3] != '=') bytes.push_back(static_cast<unsigned char>(w));
  }
  std::vector<float> f(bytes.size() / 4);
  std::memcpy(f.data(), bytes.data(), f.size() * 4);
  return f;
}

// A session's event stream read by a thread of its own: the scenes and frames so far.
class Stream {
 public:
  Stream(const TestServer& s, const std::string& id) : client_(s.client()) {
    thread_ = std::thread([this, id] {
      auto res = client_.Get(("/api/stream?session=" + id).c_str(),
                             [this](const char* data, std::size_t size) {
                               std::lock_guard lock(m_);
                               buffer_.append(data, size);
                               parse();
                               cv_.notify_all();
                               return !cancel_;
                             });
      std::lock_guard lock(m_);
      status_ = res ? res->status : -1;
      ended_ = true;
      cv_.notify_all();
    });
  }
  ~Stream() {
    cancel();
    thread_.join();
  }
  // Ends the stream from this side at its next chunk (frames or a ping, at most 0.5 s apart).
  void cancel() { cancel_ = true; }

  // Waits for a frame satisfying pred; returns it (null on timeout or end).
  json wait_frame(const std::function<bool(const json&)>& pred,
                  std::chrono::milliseconds timeout = 10s) {
    std::unique_lock lock(m_);
    json found;
    // Frames up to the one found, or all that do not match, are consumed.
    cv_.wait_for(lock, timeout, [&] {
      for (std::size_t i = 0; i < frames_.size(); ++i)
        if (pred(frames_[i])) {
          found = frames_[i];
          frames_.erase(frames_.begin(), frames_.begin() + static_cast<std::ptrdiff_t>(i) + 1);
          return true;
        }
      frames_.clear();
      return ended_;
    });
    return found;
  }
  json wait_frame(std::chrono::milliseconds timeout = 10s) {
    return wait_frame([](const json& f) { return f["cost"]["steps"] > 0; }, timeout);
  }
  json scene(std::chrono::milliseconds timeout = 10s) {
    std::unique_lock lock(m_);
    cv_.wait_for(lock, timeout, [&] { return !scenes_.empty() || ended_; });
    return scenes_.empty() ? json() : scenes_.back();
  }
  bool wait_end(std::chrono::milliseconds timeout) {
    std::unique_lock lock(m_);
    return cv_.wait_for(lock, timeout, [&] { return ended_; });
  }
  int status() {
    std::lock_guard lock(m_);
    return status_;
  }

 private:
  void parse() {
    for (auto end = buffer_.find("\n\n"); end != std::string::npos; end = buffer_.find("\n\n")) {
      const std::string event = buffer_.substr(0, end);
      buffer_.erase(0, end + 2);
      const auto data = event.find("data: ");
      if (data == std::string::npos) continue;  // a ping
      json j = json::parse(event.substr(data + 6));
      (event.rfind("event: scene", 0) == 0 ? scenes_ : frames_).push_back(std::move(j));
    }
  }

  httplib::Client client_;
  std::thread thread_;
  std::atomic<bool> cancel_{false};
  std::mutex m_;
  std::condition_variable cv_;
  std::string buffer_;
  std::vector<json> frames_, scenes_;
  bool ended_ = false;
  int status_ = 0;
};

long sessions(const TestServer& s) {
  auto res = s.client().Get("/api/status");
  return res ? json::parse(res->body)["sessions"].get<long>() : -1;
}

TEST(ServeHttp, ListsWhatOdestudyListLists) {
  TestServer s;
  const json listed = app::list_json();
  auto problems = s.client().Get("/api/problems");
  auto integrators = s.client().Get("/api/integrators");
  ASSERT_TRUE(problems && integrators);
  EXPECT_EQ(json::parse(problems->body), listed["problems"]);
  EXPECT_EQ(json::parse(integrators->body), listed["integrators"]);
  auto missing = s.client().Get("/api/nothing");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(json::parse(missing->body)["error"], "not found: GET /api/nothing");
}

TEST(ServeHttp, TwoSessionsRunSideBySideEachWithItsOwnSetup) {
  TestServer s;
  const std::string a =
      start_session(s, {{"set", {{"n", 6}}}, {"realtime", false}, {"substeps", 3}});
  const std::string b =
      start_session(s, {{"set", {{"n", 5}}}, {"integrator", "rk4"}, {"dt", "1e-4"}});
  ASSERT_NE(a, b);
  Stream sa(s, a), sb(s, b);
  const json scene_a = sa.scene(), scene_b = sb.scene();
  EXPECT_EQ(scene_a["geometry"]["particles"], 36);
  EXPECT_EQ(scene_b["geometry"]["particles"], 25);
  // Counted by each session's own problem: one force a step, four for RK4.
  const json fa = sa.wait_frame(), fb = sb.wait_frame();
  ASSERT_FALSE(fa.is_null());
  ASSERT_FALSE(fb.is_null());
  EXPECT_EQ(fa["cost"]["steps"], 3);
  EXPECT_EQ(fa["cost"]["rhs_per_step"], 1.0);
  EXPECT_EQ(fb["cost"]["rhs_per_step"], 4.0);
  EXPECT_EQ(fb["h"], 1e-4);
  EXPECT_EQ(sessions(s), 2);

  // Pausing one leaves the other running.
  ASSERT_EQ(control(s, a, {{"paused", true}}).status, 200);
  const json paused = sa.wait_frame([](const json& f) { return f["paused"] == true; });
  ASSERT_FALSE(paused.is_null());
  const double tb = sb.wait_frame()["t"];
  const json later_b = sb.wait_frame([&](const json& f) { return f["t"] > tb; });
  EXPECT_FALSE(later_b.is_null());
  const json still_a = sa.wait_frame([](const json&) { return true; }, 1500ms);
  EXPECT_EQ(still_a["t"], paused["t"]);
  // A paused session takes exactly the steps it is asked for.
  ASSERT_EQ(control(s, a, {{"step", 5}}).status, 200);
  const long k = paused["step"];
  EXPECT_FALSE(sa.wait_frame([&](const json& f) { return f["step"] == k + 5; }).is_null());
}

TEST(ServeHttp, AStreamClosedMidwayFreesItsSessionOnly) {
  TestServer s;
  const std::string a = start_session(s), b = start_session(s);
  Stream sb(s, b);
  {
    Stream sa(s, a);
    ASSERT_FALSE(sa.wait_frame().is_null());
    sa.cancel();
    ASSERT_TRUE(sa.wait_end(5s));
  }
  for (int i = 0; i < 50 && sessions(s) != 1; ++i) std::this_thread::sleep_for(50ms);
  EXPECT_EQ(sessions(s), 1);
  EXPECT_EQ(control(s, a, {{"paused", true}}).status, 404);
  // The other session goes on.
  const double t = sb.wait_frame()["t"];
  EXPECT_FALSE(sb.wait_frame([&](const json& f) { return f["t"] > t; }).is_null());
  // A second stream of one session is refused.
  auto again = s.client().Get(("/api/stream?session=" + b).c_str());
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 409);
}

TEST(ServeHttp, ASessionWhoseStreamNeverOpensIsFreed) {
  TestServer s({}, 1s);
  start_session(s, {{"set", {{"n", 4}}}});
  EXPECT_EQ(sessions(s), 1);
  // Swept every 0.2 s once older than 1 s.
  for (int i = 0; i < 80 && sessions(s) != 0; ++i) std::this_thread::sleep_for(50ms);
  EXPECT_EQ(sessions(s), 0);
}

TEST(ServeHttp, MalformedRequestsGet400WithOneLineAndChangeNothing) {
  TestServer s;
  const std::string id = start_session(s);
  Stream stream(s, id);
  ASSERT_FALSE(stream.wait_frame().is_null());
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"{\"session\": ", "malformed JSON in the request body: parse error at line 1, column 13"},
      {"[1, 2]", "session: missing; accepted: the id that POST /api/session returned"},
      {"{\"dt\": 1e-4}", "session: missing; accepted: the id that POST /api/session returned"},
      {json{{"session", id}, {"bogus", 1}}.dump(), "unknown control 'bogus'; accepted: problem,"},
      {json{{"session", id}, {"integrator", "euler"}}.dump(),
       "--integrator: unknown integrator 'euler'; accepted: explicit-euler,"},
      {json{{"session", id}, {"problem", "spring"}}.dump(),
       "--problem: unknown problem 'spring'; accepted: exponential-decay,"},
      {json{{"session", id}, {"problem", "rotating-field"}}.dump(),
       "--problem: rotating-field has 1 degrees of freedom, not particles in 3D"},
      {json{{"session", id}, {"set", 5}}.dump(), "--set: invalid value '5'; accepted: an object"},
      {json{{"session", id}, {"drag", {{"particle", 1023}, {"target", {0, 0, 0}}}}}.dump(),
       "drag.particle: particle 1023 is pinned (inverse mass 0); accepted: a free particle"},
      {json{{"session", id}, {"drag", {{"particle", 5}, {"target", {0, "x", 0}}}}}.dump(),
       "drag.target: invalid value '[0,\"x\",0]'; accepted: [x, y, z], three finite numbers"},
      {json{{"session", id}, {"substeps", 0}}.dump(),
       "substeps: invalid value '0'; accepted: an integer in [1, 100000]"},
      {json{{"session", id}, {"paused", "maybe"}}.dump(),
       "paused: invalid value 'maybe'; accepted: true or false"},
  };
  for (const auto& [body, message] : bad) {
    const Reply r = post(s, "/api/control", body);
    EXPECT_EQ(r.status, 400) << body;
    const std::string error = r.body.value("error", "");
    EXPECT_EQ(error.rfind(message, 0), 0u) << body << " -> " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos);
  }
  auto unknown = post(s, "/api/control", json{{"session", "nope"}, {"paused", true}});
  EXPECT_EQ(unknown.status, 404);
  // Nothing changed, and the session goes on with its setup.
  const json scene = stream.scene();
  EXPECT_EQ(scene["integrator"], "symplectic-euler");
  const double t = stream.wait_frame()["t"];
  EXPECT_FALSE(stream.wait_frame([&](const json& f) { return f["t"] > t; }).is_null());
}

TEST(ServeHttp, ValuesOutOfRangeGetTheCommandLinesMessage) {
  TestServer s;
  const std::string id = start_session(s);
  Stream stream(s, id);
  ASSERT_FALSE(stream.wait_frame().is_null());
  struct Case {
    json control;
    std::string cli;  // the same values on the command line
  };
  const std::string run = "run --problem cloth --dt 1e-4 ";
  const std::string symplectic = run + "--integrator symplectic-euler ";
  const std::vector<Case> cases = {
      {{{"set", {{"kd", -1}}}}, symplectic + "--set kd=-1"},
      {{{"set", {{"ks_structural", "soft"}}}}, symplectic + "--set ks_structural=soft"},
      {{{"set", {{"pinned", "middle"}}}}, symplectic + "--set pinned=middle"},
      {{{"set", {{"obstacle", "sphere"}, {"sphere_z", 0}}}},
       symplectic + "--set obstacle=sphere --set sphere_z=0"},
      {{{"dt", -1}}, "run --problem cloth --integrator symplectic-euler --dt -1"},
      {{{"dt", "nan"}}, "run --problem cloth --integrator symplectic-euler --dt nan"},
      {{{"integrator", "implicit-euler-cg"}, {"opt", {{"cg_tol", 0}}}},
       run + "--integrator implicit-euler-cg --opt cg_tol=0"},
      {{{"integrator", "velocity-verlet"}, {"problem", "damped-spring"}, {"set", {{"m1", 0}}}},
       "run --problem damped-spring --integrator velocity-verlet --dt 0.01 --set m1=0"},
  };
  for (const Case& c : cases) {
    const Reply r = control(s, id, c.control);
    EXPECT_EQ(r.status, 400) << c.control.dump();
    // The command line on the same values: its one line after "odestudy: error: ".
    const testing::CliOutcome cli = testing::run_cli(c.cli);
    ASSERT_EQ(cli.code, 2) << c.cli;
    const std::string prefix = "odestudy: error: ";
    ASSERT_EQ(cli.err.rfind(prefix, 0), 0u);
    EXPECT_EQ(r.body.value("error", "") + "\n", cli.err.substr(prefix.size())) << c.cli;
  }
  const double t = stream.wait_frame()["t"];
  EXPECT_FALSE(stream.wait_frame([&](const json& f) { return f["t"] > t; }).is_null());
}

TEST(ServeHttp, SizesOverTheCapsAreRefused) {
  serve::Limits limits;
  limits.max_sessions = 2;
  limits.max_particles = 400;
  TestServer s(limits);
  // The default 32 x 32 cloth has 1024 particles: over the cap.
  EXPECT_EQ(post(s, "/api/session", json::object()).status, 400);
  const Reply big = post(s, "/api/session", json{{"set", {{"n", 21}}}});
  EXPECT_EQ(big.status, 400);
  EXPECT_EQ(big.body["error"],
            "--set (cloth): parameter n: invalid value '21'; accepted: an integer in [2, 20] "
            "(the server's cap of 400 particles)");
  // Within the cap of the command line but not the server's: the same message; within both: ok.
  const std::string b = start_session(s, {{"set", {{"n", 20}}}});
  const std::string c = start_session(s, {{"set", {{"n", 8}}}});
  ASSERT_FALSE(b.empty());
  ASSERT_FALSE(c.empty());
  EXPECT_EQ(control(s, b, {{"set", {{"n", 1000}}}}).status, 400);
  const Reply third = post(s, "/api/session", json{{"set", {{"n", 4}}}});
  EXPECT_EQ(third.status, 503);
  EXPECT_EQ(
      third.body["error"].get<std::string>().rfind("the server runs at most 2 sessions at once", 0),
      0u);
  EXPECT_EQ(sessions(s), 2);
}

TEST(ServeHttp, ADivergedRunStaysDivergedWithoutNanUntilReset) {
  TestServer s;
  // Explicit Euler at ten times its predicted limit on a small cloth.
  const std::string id = start_session(s, {{"set", {{"n", 8}}}, {"integrator", "explicit-euler"}});
  Stream stream(s, id);
  const json scene = stream.scene();
  const double h_max = scene["h_max"];
  ASSERT_GT(h_max, 0.0);
  ASSERT_EQ(control(s, id, {{"dt", 10 * h_max}}).status, 200);
  const json diverged = stream.wait_frame([](const json& f) { return f["status"] == "diverged"; });
  ASSERT_FALSE(diverged.is_null());
  EXPECT_FALSE(diverged["diverged_at"].is_null());
  EXPECT_EQ(diverged["stopped"]["integrator"], "explicit-euler");
  EXPECT_NE(diverged["message"].get<std::string>().find("at step"), std::string::npos);
  for (float x : decode_positions(diverged["positions"])) ASSERT_TRUE(std::isfinite(x));
  EXPECT_TRUE(diverged["energy"].is_number());
  // Changing the integrator or h does not clear it; later frames say the same.
  ASSERT_EQ(control(s, id, {{"integrator", "implicit-euler-cg"}}).status, 200);
  const json later = stream.wait_frame([](const json&) { return true; }, 1500ms);
  EXPECT_EQ(later["status"], "diverged");
  EXPECT_EQ(later["diverged_at"], diverged["diverged_at"]);
  // Reset starts afresh, with the integrator chosen since.
  ASSERT_EQ(control(s, id, {{"reset", true}}).status, 200);
  const json fresh = stream.wait_frame([](const json& f) { return f["status"] == "ok"; });
  ASSERT_FALSE(fresh.is_null());
  EXPECT_EQ(fresh["integrator"], "implicit-euler-cg");
  EXPECT_EQ(stream.wait_frame()["status"], "ok");
}

TEST(ServeHttp, AFrameIsOneJsonObjectWithEveryKeyAndTheStatesFloat32Positions) {
  TestServer s;
  const std::string id = start_session(s, {{"set", {{"n", 5}}}, {"paused", true}});
  Stream stream(s, id);
  const json f = stream.wait_frame([](const json&) { return true; });
  ASSERT_FALSE(f.is_null());
  std::vector<std::string> keys;
  for (const auto& [k, v] : f.items()) keys.push_back(k);
  std::sort(keys.begin(), keys.end());
  const std::vector<std::string> documented = {"compute_per_sim_second",
                                               "cost",
                                               "diverged_at",
                                               "drag",
                                               "energy",
                                               "energy0",
                                               "fps",
                                               "h",
                                               "h_max",
                                               "integrator",
                                               "message",
                                               "paused",
                                               "penetration",
                                               "positions",
                                               "realtime",
                                               "scene",
                                               "seq",
                                               "status",
                                               "step",
                                               "stopped",
                                               "substeps",
                                               "t",
                                               "wall_per_sim_second"};
  EXPECT_EQ(keys, documented);
  EXPECT_EQ(f["t"], 0.0);
  EXPECT_EQ(f["status"], "ok");
  // Paused at t = 0: the positions are the initial state's, each the float nearest its double.
  const auto cloth = make_problem("cloth", {"n=5"});
  const Vec y0 = cloth->initial_state();
  const std::vector<float> x = decode_positions(f["positions"]);
  ASSERT_EQ(static_cast<Eigen::Index>(x.size()), cloth->mechanical()->dofs());
  for (std::size_t i = 0; i < x.size(); ++i)
    ASSERT_EQ(x[i], static_cast<float>(y0[static_cast<Eigen::Index>(i)])) << "coordinate " << i;
}

TEST(ServeHttp, RealTimeKeepsSimulatedTimeWithTheWallClock) {
  TestServer s;
  // A small cloth: a frame's steps cost far less than the frame.
  const std::string id = start_session(s, {{"set", {{"n", 6}}}, {"dt", "1e-3"}});
  Stream stream(s, id);
  ASSERT_FALSE(stream.wait_frame().is_null());
  std::this_thread::sleep_for(1500ms);
  const json f = stream.wait_frame();
  ASSERT_FALSE(f["wall_per_sim_second"].is_null());
  // Simulated time lags the clock by at most one frame (1/60 s) plus the scheduling delay of
  // one frame; over the 1 s window that is within 1/4 of 1 while delays stay under 100 ms.
  EXPECT_NEAR(f["wall_per_sim_second"].get<double>(), 1.0, 0.25);
  // Frames are dropped only when a frame's work overruns its 1/60 s, which 17 steps of a 6 x 6
  // cloth (tens of microseconds) do not: well above half the rate even on a loaded machine.
  EXPECT_GT(f["fps"].get<double>(), 30.0);
}

TEST(ServeHttp, DragHoldsAParticleNearTheTarget) {
  TestServer s;
  const std::string id = start_session(s, {{"set", {{"n", 8}}}, {"dt", "2e-4"}});
  Stream stream(s, id);
  const json first = stream.wait_frame();
  const std::vector<float> x0 = decode_positions(first["positions"]);
  const int p = 3;  // a free particle of the bottom row y = 0; the corners of y = 1 are pinned
  // Within reach of the pinned edge (0.58 m from it, the cloth is 1 m long): folding, not
  // stretching, takes the particle there.
  const std::array<double, 3> target = {x0[3 * p], 0.5, 0.3};
  ASSERT_EQ(control(s, id, {{"drag", {{"particle", p}, {"target", target}}}}).status, 200);
  const auto distance = [&](const json& f) {
    const std::vector<float> x = decode_positions(f["positions"]);
    return std::hypot(x[3 * p] - target[0], x[3 * p + 1] - target[1], x[3 * p + 2] - target[2]);
  };
  const double start = distance(first);
  const json held = stream.wait_frame([&](const json& f) {
    return !f["drag"].is_null() && f["t"] > first["t"].get<double>() + 0.5;
  });
  ASSERT_FALSE(held.is_null());
  EXPECT_EQ(held["drag"]["particle"], p);
  // Held near it: the spring carries part of the cloth's weight (under 10 N) at k_drag =
  // m_p (omega_max / 8)^2, some 660 N/m here, so it sags by centimetres, not decimetres.
  EXPECT_LT(distance(held), 0.1 * start);
  ASSERT_EQ(control(s, id, {{"drag", nullptr}}).status, 200);
  EXPECT_FALSE(stream.wait_frame([](const json& f) { return f["drag"].is_null(); }).is_null());
}

TEST(ServeHttp, StoppingTheServerEndsOpenStreams) {
  auto s = std::make_unique<TestServer>();
  const std::string id = start_session(*s);
  Stream stream(*s, id);
  ASSERT_FALSE(stream.wait_frame().is_null());
  s.reset();
  EXPECT_TRUE(stream.wait_end(5s));
}

TEST(ServeCli, PortZeroPrintsTheUrlAndBadFlagsExitTwo) {
  const testing::CliOutcome bad = testing::run_cli("serve --port 70000");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.err,
            "odestudy: error: --port: invalid value '70000'; accepted: an integer in [0, "
            "65535]\n");
  const testing::CliOutcome web = testing::run_cli("serve --port 0 --web /nonexistent");
  EXPECT_EQ(web.code, 2);
  EXPECT_EQ(web.err.rfind("odestudy: error: --web: '/nonexistent' has no index.html", 0), 0u);
}

}  // namespace
}  // namespace odestudy
