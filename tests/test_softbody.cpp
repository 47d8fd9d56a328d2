// The soft body (problems/softbody/softbody.hpp): the network its builder makes from the tet
// mesh (masses, stiffnesses, pins, initial state), its analytic K and D, its invariants under
// the integrators, the embedded surface and the command line's --surface file.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "cli_run.hpp"
#include "mechanical_checks.hpp"
#include "mesh_fixtures.hpp"
#include "odestudy/analysis/stability.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/problems/softbody/softbody.hpp"

namespace odestudy {
namespace {

using namespace odestudy::testing;
using Eigen::Index;
constexpr double kEps = std::numeric_limits<double>::epsilon();

std::unique_ptr<SoftBody> make_body(const std::vector<std::string>& sets = {}) {
  Parameters p(softbody_parameters());
  for (const auto& a : sets) {
    auto [key, value] = split_assignment(a);
    p.set(key, value);
  }
  return std::make_unique<SoftBody>(p);
}

// sum of n terms in floating point: relative error below n eps (a standard bound, Higham 4.2).
TEST(SoftBody, MassIsDensityTimesTheTetVolumes) {
  const auto body = make_body();
  const mesh::TetMesh& m = body->tet_mesh();
  EXPECT_GT(body->particles(), 100);
  EXPECT_LT(body->particles(), 500) << "the default must stay a few hundred vertices";
  double volume = 0.0;
  for (double v : m.tet_volumes) volume += v;
  const double n = static_cast<double>(m.tets.size());
  EXPECT_NEAR(body->masses().sum(), 1000.0 * volume, 2.0 * n * kEps * 1000.0 * volume);
  // Every vertex carries a quarter of each of its tets.
  std::vector<double> lumped(m.vertices.size(), 0.0);
  for (std::size_t t = 0; t < m.tets.size(); ++t)
    for (Index k : m.tets[t]) lumped[k] += m.tet_volumes[t] / 4.0;
  for (Index p = 0; p < body->particles(); ++p)
    EXPECT_NEAR(body->masses()[p], 1000.0 * lumped[p], 64 * kEps * 1000.0 * lumped[p]) << p;
  // The body's volume in the edge shares: sum V_e = sum V_t, so sum k_e l0^2 = E sum V_t.
  const std::vector<double> share = edge_volumes(m);
  double shares = 0.0, energy_scale = 0.0;
  for (double v : share) shares += v;
  for (const NetworkSpring& s : body->springs())
    energy_scale += s.spring.k() * s.spring.l0 * s.spring.l0;
  const double edges = static_cast<double>(share.size());
  EXPECT_NEAR(shares, volume, 4.0 * (n + edges) * kEps * volume);
  EXPECT_NEAR(energy_scale, 1e5 * volume, 8.0 * (n + edges) * kEps * 1e5 * volume);
}

TEST(SoftBody, SpringsAreTheTetEdgesAtRest) {
  const auto body = make_body();
  const mesh::TetMesh& m = body->tet_mesh();
  ASSERT_EQ(body->springs().size(), m.edges.size());
  for (std::size_t e = 0; e < m.edges.size(); ++e) {
    const NetworkSpring& s = body->springs()[e];
    EXPECT_EQ(s.i, m.edges[e][0]);
    EXPECT_EQ(s.j, m.edges[e][1]);
    EXPECT_EQ(s.spring.l0, (m.vertices[s.j] - m.vertices[s.i]).norm());
  }
  // At rest and without gravity nothing moves: every spring at its rest length.
  const auto free_body = make_body({"g=0"});
  const Vec f = force(*free_body, free_body->rest_positions(), Vec::Zero(free_body->dofs()));
  EXPECT_LE(f.cwiseAbs().maxCoeff(), 1e-12);
}

TEST(SoftBody, StrainLawAndPlainStiffness) {
  // stiffness=modulus: both laws give the same linear stiffness k_e, so the same force.
  const auto absolute = make_body({"g=0"});
  const auto strain = make_body({"g=0", "law=strain"});
  std::mt19937 rng(3);
  const Vec x = absolute->rest_positions() + uniform(absolute->dofs(), 0.003, rng);
  const Vec v = uniform(absolute->dofs(), 0.1, rng);
  const Vec fa = force(*absolute, x, v), fs = force(*strain, x, v);
  EXPECT_LE((fa - fs).cwiseAbs().maxCoeff(), 1e-12 * fa.cwiseAbs().maxCoeff());
  // stiffness=plain: every spring ks, as on the cloth.
  const auto plain = make_body({"stiffness=plain", "ks=250"});
  for (const NetworkSpring& s : plain->springs()) ASSERT_EQ(s.spring.k(), 250.0);
}

TEST(SoftBody, LowestLayerIsPinnedAndTheInitialVelocityIsRigid) {
  const auto body = make_body({"vx=1", "vz=-2", "wz=3"});
  double z_min = HUGE_VAL;
  for (const auto& x : body->tet_mesh().vertices) z_min = std::min(z_min, x.z());
  ASSERT_FALSE(body->pinned().empty());
  for (Index p : body->pinned()) EXPECT_LE(body->tet_mesh().vertices[p].z(), z_min + 0.0175);
  // The lowest Steiner layer of the box is a full grid: more than a row of vertices.
  EXPECT_GE(body->pinned().size(), 20u);
  const Vec y = body->initial_state();
  const Index n = body->dofs();
  Vec3 c = Vec3::Zero();
  for (Index p = 0; p < body->particles(); ++p) c += body->masses()[p] * y.segment<3>(3 * p);
  c /= body->masses().sum();
  std::vector<bool> is_pinned(body->particles(), false);
  for (Index p : body->pinned()) is_pinned[p] = true;
  for (Index p = 0; p < body->particles(); ++p) {
    const Vec3 expected =
        is_pinned[p] ? Vec3::Zero()
                     : Vec3(Vec3(1, 0, -2) + Vec3(0, 0, 3).cross(Vec3(y.segment<3>(3 * p) - c)));
    EXPECT_LE((y.segment<3>(n + 3 * p) - expected).norm(), 1e-14) << p;
  }
}

// The test of tests/test_network.cpp on a deformed soft body touching a plane: central
// differences at 1e-7 m (3e-6 of the spacing) of the analytic K, at 0.01 m/s of D (the force
// is affine in v), within 1e-6 of |K|.
TEST(SoftBody, ExactStiffnessAndDampingMatchFiniteDifferences) {
  const auto body = make_body({"obstacle=plane", "anchor_ks=5", "kd=0.05"});
  std::mt19937 rng(7);
  Vec x = body->rest_positions() + uniform(body->dofs(), 0.1 * 0.035, rng);
  // Two vertices 2 mm and 1 cm deep in the floor z = -0.15.
  x[3 * 5 + 2] = -0.152;
  x[3 * 9 + 2] = -0.16;
  const Vec v = uniform(body->dofs(), 0.5, rng);
  SpMat K, D;
  ASSERT_TRUE(body->force_jacobians(0.0, x, v, &K, &D, Stiffness::exact));
  const Eigen::MatrixXd K_fd = finite_difference_jacobian(*body, x, v, true, 1e-7);
  const Eigen::MatrixXd D_fd = finite_difference_jacobian(*body, x, v, false, 0.01);
  EXPECT_LE(max_abs(Eigen::MatrixXd(K) - K_fd), 1e-6 * max_abs(K_fd));
  EXPECT_LE(max_abs(Eigen::MatrixXd(D) - D_fd), 1e-6 * max_abs(D_fd));
}

// A free body (no gravity, pins, anchors or obstacle), thrown, spinning and deformed, keeps
// its momentum under symplectic Euler: each step adds h sum f_p, zero but for round-off.
// Bound as in tests/test_network.cpp: per step 4 (N + max degree + 3) eps times the sum of
// |m v| and 2 h |f| over the springs.
TEST(SoftBody, FreeBodyKeepsItsMomentum) {
  const auto body = make_body({"g=0", "pinned=none", "vx=0.5", "vy=-0.3", "wx=4", "wz=2"});
  const Index n = body->dofs(), N = body->particles();
  std::vector<int> degree(N, 0);
  for (const NetworkSpring& s : body->springs()) ++degree[s.i], ++degree[s.j];
  const int max_degree = *std::max_element(degree.begin(), degree.end());
  std::mt19937 rng(11);
  Vec y = body->initial_state();
  y.head(n) += uniform(n, 0.002, rng);
  const Vec3 P0 = *body->momentum(y);
  EXPECT_GT(P0.norm(), 1.0);
  auto method = make_integrator("symplectic-euler");
  method->init(*body, 0.0, y);
  const double h = 5e-4;
  double allowed = 0.0, worst = 0.0;
  StepStats stats;
  const Vec y0 = y;
  for (long k = 0; k < 400; ++k) {
    double scale = 0.0;
    for (Index p = 0; p < N; ++p)
      scale += body->masses()[p] * y.segment<3>(n + 3 * p).cwiseAbs().sum();
    for (const NetworkSpring& s : body->springs())
      scale += 2.0 * h *
               spring_force(s.spring, y.segment<3>(3 * s.i), y.segment<3>(3 * s.j),
                            y.segment<3>(n + 3 * s.i), y.segment<3>(n + 3 * s.j))
                   .cwiseAbs()
                   .sum();
    allowed += 4.0 * static_cast<double>(N + max_degree + 3) * kEps * scale;
    ASSERT_EQ(method->step(*body, static_cast<double>(k) * h, h, y, stats), StepStatus::ok);
    worst = std::max(worst, (*body->momentum(y) - P0).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(worst, allowed);
  EXPECT_GT(worst, 0.0) << "round-off must show: else the test measured nothing";
  // It deformed and spun: the springs worked.
  EXPECT_GT((y.tail(n) - y0.tail(n)).norm(), 0.1);
}

// Undamped, pinned, sagging under gravity: the largest energy error over 0.2 s, at three steps
// well inside the stability limit (h_max ~ 7e-3 s), falls with the method's order: h^2 for
// velocity Verlet, h for symplectic Euler (its modified energy differs from E by O(h)). The
// least-squares slope of log error against log h within 0.15 of the order.
TEST(SoftBody, SymplecticEnergyErrorFallsWithTheOrder) {
  const auto body = make_body({"kd=0"});
  const Vec y0 = body->initial_state();
  const double e0 = *body->energy(y0);
  for (const auto& [name, order] : std::vector<std::pair<std::string, double>>{
           {"velocity-verlet", 2.0}, {"symplectic-euler", 1.0}}) {
    std::vector<double> log_h, log_e;
    for (double h : {4e-4, 2e-4, 1e-4}) {
      auto m = make_integrator(name);
      Vec y = y0;
      m->init(*body, 0.0, y);
      StepStats stats;
      double worst = 0.0;
      const long steps = std::lround(0.2 / h);
      for (long k = 0; k < steps; ++k) {
        ASSERT_EQ(m->step(*body, static_cast<double>(k) * h, h, y, stats), StepStatus::ok);
        worst = std::max(worst, std::abs(*body->energy(y) - e0));
      }
      EXPECT_GT(worst, 1e3 * kEps * std::abs(e0)) << "the error must be measurable";
      log_h.push_back(std::log(h));
      log_e.push_back(std::log(worst));
    }
    const double mh = (log_h[0] + log_h[1] + log_h[2]) / 3,
                 me = (log_e[0] + log_e[1] + log_e[2]) / 3;
    double sxy = 0, sxx = 0;
    for (int k = 0; k < 3; ++k) {
      sxy += (log_h[k] - mh) * (log_e[k] - me);
      sxx += (log_h[k] - mh) * (log_h[k] - mh);
    }
    EXPECT_NEAR(sxy / sxx, order, 0.15) << name;
  }
}

// Every integrator that applies runs the default body a few steps of 1e-3 s (inside every
// explicit method's limit but explicit Euler's, run at 1e-4 s), CVODE to 5e-3 s.
TEST(SoftBody, EveryIntegratorRunsTheDefaultBody) {
  const auto body = make_body();
  int ran = 0;
  for (const IntegratorEntry& e : integrator_registry()) {
    auto m = e.make(Parameters(e.options));
    if (m->not_applicable(*body)) continue;
    Vec y = body->initial_state();
    m->init(*body, 0.0, y);
    StepStats stats;
    const double h = e.info.adaptive ? 5e-3 : e.info.name == "explicit-euler" ? 1e-4 : 1e-3;
    for (int k = 0; k < (e.info.adaptive ? 1 : 5); ++k)
      ASSERT_EQ(m->step(*body, k * h, h, y, stats), StepStatus::ok)
          << e.info.name << " " << stats.message;
    EXPECT_TRUE(y.allFinite()) << e.info.name;
    // Under gravity the unpinned vertices fall.
    EXPECT_LT(y.segment(body->dofs(), body->dofs()).sum() - 0.0, 0.0) << e.info.name;
    ++ran;
  }
  EXPECT_GE(ran, 10);
}

TEST(SoftBody, SameSeedSameNetworkBitForBit) {
  const auto a = make_body({"seed=5"}), b = make_body({"seed=5"}), c = make_body({"seed=6"});
  EXPECT_EQ(a->rest_positions(), b->rest_positions());
  EXPECT_EQ(a->masses(), b->masses());
  ASSERT_EQ(a->springs().size(), b->springs().size());
  for (std::size_t e = 0; e < a->springs().size(); ++e) {
    const NetworkSpring &s = a->springs()[e], &t = b->springs()[e];
    EXPECT_TRUE(s.i == t.i && s.j == t.j && s.spring.ks == t.spring.ks &&
                s.spring.l0 == t.spring.l0 && s.spring.kd == t.spring.kd)
        << e;
  }
  EXPECT_EQ(a->pinned(), b->pinned());
  EXPECT_EQ(a->surface_positions(a->initial_state()), b->surface_positions(b->initial_state()));
  EXPECT_NE(a->rest_positions().size() == c->rest_positions().size()
                ? (a->rest_positions() - c->rest_positions()).norm()
                : 1.0,
            0.0)
      << "another seed must give another body";
}

// x_s = sum w_k x_k is affine in the vertices: A x + b moves it to A x_s + b, up to
// (sum w - 1) b and the rounding of the sums (4 terms of |A| |x| + |b|).
TEST(SoftBody, SurfaceFollowsAnAffineMap) {
  const auto body = make_body({"shape=sphere", "spacing=0.4"});
  const mesh::TetMesh& m = body->tet_mesh();
  const Vec x = body->rest_positions();
  const Vec xs = body->surface_positions(x);
  // At rest the embedded surface is the input surface (scaled).
  for (Index s = 0; s < body->surface_vertices(); ++s)
    EXPECT_LE((xs.segment<3>(3 * s) - m.surface.vertices[s]).norm(), 1e-14) << s;
  const Mat3 A = (Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix() *
                  Vec3(1.5, 0.5, 2.0).asDiagonal())
                     .eval();
  const Vec3 b(0.3, -1.0, 2.0);
  Vec y(x.size());
  for (Index p = 0; p < body->particles(); ++p) y.segment<3>(3 * p) = A * x.segment<3>(3 * p) + b;
  const Vec ys = body->surface_positions(y);
  const double size = A.cwiseAbs().maxCoeff() * x.cwiseAbs().maxCoeff() + b.cwiseAbs().maxCoeff();
  for (Index s = 0; s < body->surface_vertices(); ++s) {
    double sum = 0.0;
    for (double w : m.embedding[s].weights) sum += w;
    const double bound = std::abs(sum - 1.0) * b.norm() + 32.0 * kEps * size;
    EXPECT_LE((ys.segment<3>(3 * s) - (A * xs.segment<3>(3 * s) + b)).cwiseAbs().maxCoeff(), bound)
        << s;
  }
}

// The soft body's step limits (analysis/stability/softbody.cpp, quick points): the bisected
// h_max of the symplectic methods within 10% of 2 / omega_max from Spectra (the cloth's
// criterion, tests/test_stability.cpp), h_max ~ E^(-1/2) within 0.05.
TEST(SoftBody, StepLimitBesideTheSpectralPrediction) {
  for (const char* name : {"symplectic-euler", "velocity-verlet"}) {
    const auto rows =
        stability_rows(StabilityTest::softbody, *find_integrator(name), StabilityOptions{true, {}});
    int compared = 0;
    for (const auto& r : rows) {
      if (r.ratio) {
        EXPECT_NEAR(*r.ratio, 1.0, 0.1) << name << " " << r.quantity;
        ++compared;
      }
      if (r.quantity == "exponent of dt_max in E") {
        ASSERT_TRUE(r.measured.has_value());
        EXPECT_NEAR(*r.measured, -0.5, 0.05) << name;
      }
    }
    EXPECT_GE(compared, 4) << name;
  }
}

std::vector<std::vector<double>> read_csv(const std::string& path, std::string& header) {
  std::ifstream in(path);
  std::getline(in, header);
  std::vector<std::vector<double>> rows;
  for (std::string line; std::getline(in, line);) {
    std::vector<double> row;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

// --surface: the header t,x0,y0,z0,...; one row per --trajectory row, at the same t; each row
// the embedding of that row's positions (17 digits round-trip, so the same doubles).
TEST(SoftBodyCli, SurfaceFileHasTheTrajectorysFrames) {
  const TempDir dir("softbody_surface");
  const std::string traj = dir.file("t.csv"), surf = dir.file("s.csv");
  const CliOutcome o = run_cli(
      "run --problem softbody --integrator velocity-verlet --dt 1e-3 --t-end 0.02 --every 4 "
      "--set wz=2 --trajectory " +
      traj + " --surface " + surf);
  ASSERT_EQ(o.code, 0) << o.err;
  std::string th, sh;
  const auto t_rows = read_csv(traj, th), s_rows = read_csv(surf, sh);
  const auto body = make_body({"wz=2"});
  const Index m = body->surface_vertices(), n = body->dofs();
  std::string expected = "t";
  for (Index k = 0; k < m; ++k) expected += fmt::format(",x{0},y{0},z{0}", k);
  EXPECT_EQ(sh, expected);
  ASSERT_EQ(s_rows.size(), 6u) << "t = 0, 4, 8, 12, 16, 20 ms";
  ASSERT_EQ(t_rows.size(), s_rows.size());
  for (std::size_t r = 0; r < s_rows.size(); ++r) {
    ASSERT_EQ(s_rows[r].size(), static_cast<std::size_t>(1 + 3 * m));
    EXPECT_EQ(s_rows[r][0], t_rows[r][0]);
    Vec x(n);
    for (Index k = 0; k < n; ++k) x[k] = t_rows[r][1 + k];
    const Vec xs = body->surface_positions(x);
    for (Index k = 0; k < 3 * m; ++k) ASSERT_EQ(s_rows[r][1 + k], xs[k]) << r << " " << k;
  }
}

// --surface FILE writes the triangles once beside the frames, FILE.triangles.csv: the header
// a,b,c and exactly the surface's triangles, 0-based indices of the frame columns, oriented
// outward. Read back and laid over a frame they make a closed, consistently oriented surface
// (checked_topology) whose enclosed volume is positive; at t = 0 it is the input surface's
// volume to round-off (the frame's positions agree with the surface to 1e-14 m on a 0.2 m
// body, so the volume's relative error is a few 1e-13), and after a spin the volume of the
// rigidly turned, slightly deformed body stays positive.
TEST(SoftBodyCli, SurfaceTrianglesBesideTheFrames) {
  const TempDir dir("softbody_triangles");
  const std::string surf = dir.file("drop.csv");
  const CliOutcome o = run_cli(
      "run --problem softbody --integrator velocity-verlet --dt 1e-3 --t-end 0.05 --every 10 "
      "--set wz=20 --surface " +
      surf);
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string tri = dir.file("drop.triangles.csv");
  ASSERT_TRUE(std::filesystem::exists(tri));
  std::string th, sh;
  const auto t_rows = read_csv(tri, th), s_rows = read_csv(surf, sh);
  EXPECT_EQ(th, "a,b,c");
  const auto body = make_body({"wz=20"});
  const auto& surface = body->tet_mesh().surface;
  const Index m = body->surface_vertices();
  ASSERT_EQ(t_rows.size(), surface.triangles.size());
  mesh::TriangleMesh read;
  for (std::size_t k = 0; k < t_rows.size(); ++k) {
    ASSERT_EQ(t_rows[k].size(), 3u) << k;
    std::array<Index, 3> t{};
    for (int c = 0; c < 3; ++c) {
      t[c] = static_cast<Index>(t_rows[k][c]);
      ASSERT_EQ(static_cast<double>(t[c]), t_rows[k][c]) << "an integer index, row " << k;
      ASSERT_GE(t[c], 0) << k;
      ASSERT_LT(t[c], m) << k;
    }
    EXPECT_EQ(t, surface.triangles[k]) << k;
    read.triangles.push_back(t);
  }
  ASSERT_GE(s_rows.size(), 2u);
  for (const auto* row : {&s_rows.front(), &s_rows.back()}) {
    read.vertices.clear();
    for (Index k = 0; k < m; ++k)
      read.vertices.emplace_back((*row)[1 + 3 * k], (*row)[2 + 3 * k], (*row)[3 + 3 * k]);
    EXPECT_NO_THROW(mesh::checked_topology(read, "file", surf));
    EXPECT_GT(mesh::enclosed_volume(read), 0.0) << "t = " << (*row)[0];
  }
  read.vertices.clear();
  for (Index k = 0; k < m; ++k)
    read.vertices.emplace_back(s_rows.front()[1 + 3 * k], s_rows.front()[2 + 3 * k],
                               s_rows.front()[3 + 3 * k]);
  const double v0 = mesh::enclosed_volume(surface);
  EXPECT_NEAR(mesh::enclosed_volume(read), v0, 1e-12 * v0);
}

// The frames and their triangles appear together or not at all: when either cannot be renamed
// into place (a folder stands there), the run fails and leaves neither file, nor a temporary.
TEST(SoftBodyCli, SurfaceFilesCompleteOrAbsent) {
  for (const std::string blocked : {"s.csv", "s.triangles.csv"}) {
    const TempDir dir("softbody_atomic");
    std::filesystem::create_directory(dir.file(blocked));
    const CliOutcome o =
        run_cli("run --problem softbody --integrator rk4 --dt 1e-3 --t-end 0.005 --surface " +
                dir.file("s.csv"));
    EXPECT_NE(o.code, 0) << blocked;
    EXPECT_NE(o.err.find("--surface"), std::string::npos) << o.err;
    for (const std::string name : {"s.csv", "s.triangles.csv"}) {
      if (name == blocked) continue;
      EXPECT_FALSE(std::filesystem::exists(dir.file(name))) << blocked;
    }
    const std::filesystem::path folder = std::filesystem::path(dir.file(blocked)).parent_path();
    int files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(folder)) {
      (void)entry;
      ++files;
    }
    EXPECT_EQ(files, 1) << "only the blocking folder " << blocked;
  }
}

TEST(SoftBodyCli, BadParametersExitTwoWithOneLine) {
  const TempDir dir("softbody_bad");
  for (const std::string& args :
       {std::string("--set E=-1"), std::string("--set pinned=top"),
        std::string("--set stiffness=lame"),
        std::string("--set obstacle=plane --set plane_offset=0"),
        std::string("--set obstacle=sphere --set sphere_z=0"),
        std::string("--set obstacle=plane --set plane_nz=0"), std::string("--set spacing=0"),
        std::string("--set shape=mesh")}) {
    const CliOutcome o =
        run_cli("run --problem softbody --integrator rk4 --dt 1e-3 --t-end 0.01 " + args);
    EXPECT_EQ(o.code, 2) << args;
    EXPECT_EQ(std::count(o.err.begin(), o.err.end(), '\n'), 1) << args << ": " << o.err;
  }
  const std::string out = dir.file("s.csv");
  const CliOutcome cloth =
      run_cli("run --problem cloth --integrator rk4 --dt 1e-3 --t-end 0.01 --surface " + out);
  EXPECT_EQ(cloth.code, 2);
  EXPECT_NE(cloth.err.find("--surface"), std::string::npos) << cloth.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace odestudy
