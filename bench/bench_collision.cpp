// The collision library's costs (collision/), one core, side by side with brute force and
// the peers in one run:
//   broad_phase           Teschner's spatial hash (vertices hashed, every tet visits its box's
//                         cells) on one deformed body testing itself: ns per tet, 1k .. 300k
//                         tets (linear if ns/tet stays flat)
//   broad_phase_brute     every (vertex, tet) pair with the box test, small sizes
//   broad_phase_fcl_tree  FCL 0.7's dynamic AABB tree, tets and vertices as boxes in two
//   broad_phase_fcl_hash  managers (refit/rehash, then collide), and its spatial hashing
//   tet_pair_phase        the tets' boxes in the hash (each in its corner cell), each
//                         overlapping pair once
//   broad_phase_copies    the 1k body of broad_phase, 1 to 200 copies side by side: the
//                         working set grows, the work per tet does not
//   broad_phase_hashed,   the same with the tables always hashed (DetectionSettings::
//   tet_pair_phase_hashed dense_cells = false; the layout before the dense one), for the
//                         comparison in one run; counter dense: the layout the run had
//   vertex_in_tet         the narrow phase per candidate: barycentric test, exact signs
//   tet_tet, tet_tet_cgal the exact tet-tet test per candidate pair, ours (the plain form:
//                         every face sign by orient3d) and CGAL's do_intersect with its
//                         filtered kernel (Epick)
//   tet_tet_shapes        the same pairs as detection tests them: the separating-plane filter,
//                         then the exact test on the per-tet data (TetShape: orientation, face
//                         normals; computed outside the clock, as detection does once a tet)
//   tet_tet_shapes_unfiltered  the exact test on the per-tet data alone (the filter fused away)
//   tet_tet_exact_plain,  the pairs the filter leaves (detection's tet_exact_tests): the plain
//   tet_tet_exact_shapes  exact test and the one on the per-tet data
//   orient3d, orient3d_cgal  one predicate call, in general position and on a lattice
//   response              naive and consistent penalty forces, per penetrating point
//   broad_phase_in_turn   bodies of N tets, 300k tets in all, each with its own detector,
//                         detected one after another: ns a tet without the data in caches
//   detection             two bodies of N tets each pressed into each other, 3 cells deep or
//                         half a cell: the whole detection (points; with self-collision; with
//                         tet pairs) and with the consistent response: ms per call;
//                         tet_exact_tests: the tet pairs the separating-plane filter left to
//                         the exact test
// Per-item counters (ns_per_tet, ns_per_test, ns_per_point, ms_per_call) are the thread's CPU
// time per item: on the shared machine wall time includes other processes' turns.
// Bodies: n x n x n cells of 0.1 m, six tets each (collision/box_mesh.hpp), n = round((N /
// 6)^(1/3)), every vertex displaced by up to 0.15 of a cell (seeded), cell size l = the mean
// edge length, table size the smallest prime >= 2 x vertices.
#include <benchmark/benchmark.h>

#include <cmath>
#include <ctime>
#include <memory>
#include <random>

#include "bench/collision_peers.hpp"
#include "odestudy/collision/box_mesh.hpp"
#include "odestudy/collision/detection.hpp"
#include "odestudy/collision/predicates.hpp"
#include "odestudy/collision/response.hpp"

namespace odestudy::bench {

namespace {

constexpr double kCell = 0.1;  // the mesh's cell side [m]

struct BenchBody {
  std::shared_ptr<const TetBody> body;
  std::vector<double> x;
  BodyState state(bool self) const { return {body.get(), x, self}; }
};

int cells_per_side(long tets) {
  return std::max(1, static_cast<int>(std::lround(std::cbrt(static_cast<double>(tets) / 6.0))));
}

// About `tets` tets in a cube at `offset`, every vertex moved by up to 0.15 cells.
BenchBody cube(long tets, const Vec3& offset, unsigned seed) {
  const int n = cells_per_side(tets);
  const TetMeshData mesh = box_tet_mesh({n, n, n}, offset, offset + Vec3::Constant(n * kCell));
  BenchBody b{std::make_shared<TetBody>(mesh), mesh.x};
  std::mt19937 g(seed);
  std::uniform_real_distribution<double> u(-0.15 * kCell, 0.15 * kCell);
  for (double& c : b.x) c += u(g);
  return b;
}

// Two cubes of `tets` tets each, the second pressed `depth` cells deep into the first and
// shifted sideways: both have penetrating points (the first's top in the second's bottom, and
// the reverse), as in two soft bodies squeezed together. depth 3: deep (a fifth of the side
// at 20k tets), 0.5: a shallow contact.
std::vector<BenchBody> pressed_pair(long tets, double depth = 3.0) {
  const double side = cells_per_side(tets) * kCell;
  std::vector<BenchBody> bodies;
  bodies.push_back(cube(tets, Vec3::Zero(), 1));
  bodies.push_back(cube(tets, Vec3(0.3 * side, 0.2 * side, side - depth * kCell), 2));
  return bodies;
}

std::vector<BodyState> states(const std::vector<BenchBody>& bodies, bool self) {
  std::vector<BodyState> s;
  for (const BenchBody& b : bodies) s.push_back(b.state(self));
  return s;
}

double tets_of(std::span<const BodyState> bodies) {
  double n = 0;
  for (const BodyState& b : bodies) n += static_cast<double>(b.body->tets().size());
  return n;
}

// The thread's CPU time: on this shared machine the wall time of a loop includes the time
// other processes held the core, so the per-item counters are CPU time (single-threaded
// code: the same as the wall time on an idle core). Google Benchmark's own columns show both.
class CpuStopwatch {
 public:
  CpuStopwatch() { start_ = now(); }
  double seconds() const { return now() - start_; }

 private:
  static double now() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
  }
  double start_;
};

// Runs `run` once (warm-up), then as the timed loop; its CPU time.
template <class Run>
double timed(benchmark::State& state, Run&& run) {
  run();
  CpuStopwatch w;
  for (auto _ : state) {
    run();
    benchmark::ClobberMemory();
  }
  return w.seconds();
}

// Time per item in ns, from the timed loop's CPU time.
void per_item(benchmark::State& state, const char* name, double items, double seconds) {
  state.counters[name] =
      1e9 * seconds /
      (items * static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1)));
}

// ---- broad phase -------------------------------------------------------------------------

// dense_cells: the tables' dense layout where the cells fit (the default), or always the
// hash (the layout before it, for the comparison in one run).
void broad_phase_layout(benchmark::State& state, bool dense_cells) {
  const BenchBody b = cube(state.range(0), Vec3::Zero(), 3);
  const std::vector<BodyState> bodies = {b.state(true)};
  CollisionDetector detector({.dense_cells = dense_cells});
  std::size_t candidates = 0, tests = 0;
  const auto run = [&] {
    tests = 0;
    candidates = detector.for_each_vertex_tet_candidate(
        bodies, [&](std::uint32_t, std::uint32_t, const Tet&, std::uint32_t, std::uint32_t,
                    const Vec3&) { ++tests; });
  };
  const double seconds = timed(state, run);
  const double tets = tets_of(bodies);
  per_item(state, "ns_per_tet", tets, seconds);
  state.counters["tets"] = tets;
  state.counters["candidates_per_tet"] = static_cast<double>(candidates) / tets;
  state.counters["tests_per_tet"] = static_cast<double>(tests) / tets;
  state.counters["dense"] = detector.dense();
}
void broad_phase(benchmark::State& state) {
  broad_phase_layout(state, true);
}
void broad_phase_hashed(benchmark::State& state) {
  broad_phase_layout(state, false);
}

// The 1k-tet body of broad_phase repeated `copies` times side by side (apart, each testing
// itself): the same boundary fraction and candidates per tet as at 1k, a working set that
// grows with the copies. It tells a cache effect (ns a tet grows) from the surface's share
// of the work (it would not).
void broad_phase_copies(benchmark::State& state) {
  std::vector<BenchBody> copies;
  for (long k = 0; k < state.range(0); ++k) {
    copies.push_back(
        cube(1000, Vec3(1.5 * static_cast<double>(k), 0.0, 0.0), 3 + static_cast<unsigned>(k)));
  }
  const std::vector<BodyState> bodies = states(copies, true);
  CollisionDetector detector;
  std::size_t candidates = 0;
  const auto run = [&] {
    candidates = detector.for_each_vertex_tet_candidate(
        bodies, [&](std::uint32_t, std::uint32_t, const Tet&, std::uint32_t, std::uint32_t,
                    const Vec3&) {});
  };
  const double seconds = timed(state, run);
  const double tets = tets_of(bodies);
  per_item(state, "ns_per_tet", tets, seconds);
  state.counters["candidates_per_tet"] = static_cast<double>(candidates) / tets;
  state.counters["dense"] = detector.dense();
}
// Bodies of about N tets, as many as make 300k tets in all, each with its own detector,
// detected one after another: no body's detection finds its data in the caches from its own
// previous call (as in a simulation, where the force and integrator passes run in between);
// at 300k it is broad_phase's one body. ns a tet from memory at every size, beside
// broad_phase, where one body is detected again and again (the smaller ones from the caches).
void broad_phase_in_turn(benchmark::State& state) {
  const long count = std::max(1L, std::lround(300000.0 / static_cast<double>(state.range(0))));
  std::vector<BenchBody> copies;
  for (long k = 0; k < count; ++k) {
    copies.push_back(cube(state.range(0), Vec3(1.5 * static_cast<double>(k), 0.0, 0.0),
                          3 + static_cast<unsigned>(k)));
  }
  const std::vector<BodyState> bodies = states(copies, true);
  std::vector<CollisionDetector> detectors(bodies.size());
  std::size_t candidates = 0;
  const auto run = [&] {
    candidates = 0;
    for (std::size_t k = 0; k < bodies.size(); ++k) {
      candidates += detectors[k].for_each_vertex_tet_candidate(
          std::span(&bodies[k], 1), [&](std::uint32_t, std::uint32_t, const Tet&, std::uint32_t,
                                        std::uint32_t, const Vec3&) {});
    }
  };
  const double seconds = timed(state, run);
  const double tets = tets_of(bodies);
  per_item(state, "ns_per_tet", tets, seconds);
  state.counters["bodies"] = static_cast<double>(count);
  state.counters["candidates_per_tet"] = static_cast<double>(candidates) / tets;
}
void broad_phase_brute(benchmark::State& state) {
  const BenchBody b = cube(state.range(0), Vec3::Zero(), 3);
  const BodyState body = b.state(true);
  const auto& tets = body.body->tets();
  std::size_t candidates = 0;
  const double seconds = timed(state, [&] {
    candidates = 0;
    for (std::uint32_t t = 0; t < tets.size(); ++t) {
      const Aabb box = box_of(tet_positions(body, t));
      for (std::uint32_t v = 0; v < body.body->vertex_count(); ++v) {
        candidates += box.contains(vertex_position(body.x, v));
      }
    }
    benchmark::DoNotOptimize(candidates);
  });
  per_item(state, "ns_per_tet", static_cast<double>(tets.size()), seconds);
  state.counters["tets"] = static_cast<double>(tets.size());
  state.counters["in_box_per_tet"] = static_cast<double>(candidates) / tets.size();
}

#ifdef ODESTUDY_HAVE_FCL
void broad_phase_fcl(benchmark::State& state, FclBroadPhase::Kind kind) {
  const BenchBody b = cube(state.range(0), Vec3::Zero(), 3);
  const BodyState body = b.state(true);
  FclBroadPhase fcl(kind, body, body.body->mean_rest_edge_length());
  std::size_t candidates = 0;
  const double seconds = timed(state, [&] { candidates = fcl.candidates(body); });
  const double tets = static_cast<double>(body.body->tets().size());
  per_item(state, "ns_per_tet", tets, seconds);
  state.counters["tets"] = tets;
  state.counters["in_box_per_tet"] = static_cast<double>(candidates) / tets;
}
void broad_phase_fcl_tree(benchmark::State& state) {
  broad_phase_fcl(state, FclBroadPhase::Kind::dynamic_aabb_tree);
}
void broad_phase_fcl_hash(benchmark::State& state) {
  broad_phase_fcl(state, FclBroadPhase::Kind::spatial_hashing);
}
#endif

void tet_pair_phase_layout(benchmark::State& state, bool dense_cells) {
  const BenchBody b = cube(state.range(0), Vec3::Zero(), 3);
  const std::vector<BodyState> bodies = {b.state(true)};
  CollisionDetector detector({.dense_cells = dense_cells});
  std::size_t pairs = 0;
  const auto run = [&] {
    pairs = 0;
    detector.for_each_tet_pair_candidate(
        bodies, [&](std::uint32_t, std::uint32_t, std::uint32_t, std::uint32_t) { ++pairs; });
  };
  const double seconds = timed(state, run);
  const double tets = tets_of(bodies);
  per_item(state, "ns_per_tet", tets, seconds);
  state.counters["tets"] = tets;
  state.counters["pairs_per_tet"] = static_cast<double>(pairs) / tets;
  state.counters["dense"] = detector.tet_pairs_dense();
}
void tet_pair_phase(benchmark::State& state) {
  tet_pair_phase_layout(state, true);
}
void tet_pair_phase_hashed(benchmark::State& state) {
  tet_pair_phase_layout(state, false);
}

// ---- narrow phase ------------------------------------------------------------------------

// The candidates the broad phase hands to the narrow phase on the pressed pair.
struct Candidates {
  std::vector<std::pair<Vec3, Tet>> vertex_tet;
  std::vector<std::pair<Tet, Tet>> tet_tet;
};

Candidates candidates_of(long tets) {
  const std::vector<BenchBody> bodies = pressed_pair(tets);
  const std::vector<BodyState> s = states(bodies, false);
  CollisionDetector detector;
  Candidates c;
  detector.for_each_vertex_tet_candidate(s, [&](std::uint32_t, std::uint32_t, const Tet& tet,
                                                std::uint32_t, std::uint32_t, const Vec3& p) {
    c.vertex_tet.push_back({p, tet});
  });
  detector.for_each_tet_pair_candidate(
      s, [&](std::uint32_t ba, std::uint32_t ta, std::uint32_t bb, std::uint32_t tb) {
        c.tet_tet.push_back({tet_positions(s[ba], ta), tet_positions(s[bb], tb)});
      });
  return c;
}

void vertex_in_tet(benchmark::State& state) {
  const Candidates c = candidates_of(state.range(0));
  std::size_t hits = 0;
  const double seconds = timed(state, [&] {
    hits = 0;
    std::array<double, 4> weights;
    for (const auto& [p, tet] : c.vertex_tet) hits += point_in_tet(p, tet, &weights);
    benchmark::DoNotOptimize(hits);
  });
  per_item(state, "ns_per_test", static_cast<double>(c.vertex_tet.size()), seconds);
  state.counters["tests"] = static_cast<double>(c.vertex_tet.size());
  state.counters["hit_fraction"] = static_cast<double>(hits) / c.vertex_tet.size();
}

// `test(k)` on every pair k of `count`: ns a test and the share that intersects.
template <class Test>
void time_tet_tests(benchmark::State& state, std::size_t count, Test&& test) {
  std::size_t hits = 0;
  const double seconds = timed(state, [&] {
    hits = 0;
    for (std::size_t k = 0; k < count; ++k) hits += test(k);
    benchmark::DoNotOptimize(hits);
  });
  per_item(state, "ns_per_test", static_cast<double>(count), seconds);
  state.counters["tests"] = static_cast<double>(count);
  state.counters["hit_fraction"] = static_cast<double>(hits) / count;
}

// The candidates' tets with their per-tet data (detection computes it once a tet; here once a
// pair, outside the clock), all of them or only those the separating-plane filter leaves.
std::vector<std::pair<TetShape, TetShape>> shaped_pairs(const Candidates& c, bool filtered) {
  std::vector<std::pair<TetShape, TetShape>> r;
  for (const auto& [a, b] : c.tet_tet) {
    const TetShape sa = tet_shape(a), sb = tet_shape(b);
    if (!filtered || !tets_separated(sa, sb)) r.push_back({sa, sb});
  }
  return r;
}

// Every candidate: the plain test (every face sign by orient3d), and the filter then the
// exact test on the per-tet data (what detection does a candidate).
void tet_tet(benchmark::State& state) {
  const Candidates c = candidates_of(state.range(0));
  time_tet_tests(state, c.tet_tet.size(), [&](std::size_t k) {
    return tets_intersect(c.tet_tet[k].first, c.tet_tet[k].second);
  });
}
void tet_tet_shapes(benchmark::State& state) {
  const auto pairs = shaped_pairs(candidates_of(state.range(0)), false);
  time_tet_tests(state, pairs.size(),
                 [&](std::size_t k) { return tets_intersect(pairs[k].first, pairs[k].second); });
}

// The exact test alone on every candidate (the filter fused into its face signs).
void tet_tet_shapes_unfiltered(benchmark::State& state) {
  const auto pairs = shaped_pairs(candidates_of(state.range(0)), false);
  time_tet_tests(state, pairs.size(), [&](std::size_t k) {
    return tets_intersect_exact(pairs[k].first, pairs[k].second);
  });
}

// The pairs the filter leaves (detection's tet_exact_tests): the plain exact test against
// the exact test on the per-tet data.
void tet_tet_exact_plain(benchmark::State& state) {
  const auto pairs = shaped_pairs(candidates_of(state.range(0)), true);
  time_tet_tests(state, pairs.size(), [&](std::size_t k) {
    return tets_intersect(pairs[k].first.x, pairs[k].second.x);
  });
}
void tet_tet_exact_shapes(benchmark::State& state) {
  const auto pairs = shaped_pairs(candidates_of(state.range(0)), true);
  time_tet_tests(state, pairs.size(), [&](std::size_t k) {
    return tets_intersect_exact(pairs[k].first, pairs[k].second);
  });
}

#ifdef ODESTUDY_HAVE_CGAL
void tet_tet_cgal(benchmark::State& state) {
  const Candidates c = candidates_of(state.range(0));
  const CgalTetPairs pairs(c.tet_tet);
  std::size_t hits = 0;
  const double seconds = timed(state, [&] { hits = pairs.count_intersecting(); });
  per_item(state, "ns_per_test", static_cast<double>(c.tet_tet.size()), seconds);
  state.counters["tests"] = static_cast<double>(c.tet_tet.size());
  state.counters["hit_fraction"] = static_cast<double>(hits) / c.tet_tet.size();
}
#endif

// 4 x 4096 points: in general position (range 1), or on the lattice {0, 1, 2}^3 where about a
// third of the quadruples are coplanar and go to the exact stage (range 0).
std::vector<Vec3> predicate_points(bool general) {
  std::mt19937 g(17);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> lattice(0, 2);
  std::vector<Vec3> p(4 * 4096);
  for (Vec3& v : p) {
    v = general ? Vec3(u(g), u(g), u(g)) : Vec3(lattice(g), lattice(g), lattice(g)) * 0.1;
  }
  return p;
}

void orient3d_ours(benchmark::State& state) {
  const std::vector<Vec3> p = predicate_points(state.range(0) == 1);
  long sum = 0;
  const double seconds = timed(state, [&] {
    sum = 0;
    for (std::size_t i = 0; i + 3 < p.size(); i += 4)
      sum += orient3d(p[i], p[i + 1], p[i + 2], p[i + 3]);
    benchmark::DoNotOptimize(sum);
  });
  per_item(state, "ns_per_call", static_cast<double>(p.size() / 4), seconds);
  state.counters["sign_sum"] = static_cast<double>(sum);
}

#ifdef ODESTUDY_HAVE_CGAL
void orient3d_cgal(benchmark::State& state) {
  const std::vector<Vec3> p = predicate_points(state.range(0) == 1);
  long sum = 0;
  // The conversion to CGAL points (4 per call) is inside orientation_sum, and in the time.
  const double seconds = timed(state, [&] { sum = CgalTetPairs::orientation_sum(p); });
  per_item(state, "ns_per_call_with_conversion", static_cast<double>(p.size() / 4), seconds);
  state.counters["sign_sum"] = static_cast<double>(sum);
}
#endif

// ---- response and the whole detection --------------------------------------------------------

void response(benchmark::State& state) {
  const auto method = state.range(1) == 0 ? ResponseMethod::naive : ResponseMethod::consistent;
  const std::vector<BenchBody> bodies = pressed_pair(state.range(0));
  const std::vector<BodyState> s = states(bodies, false);
  CollisionDetector detector;
  detector.detect(s);
  PenaltyResponse r({method, 1e3});
  const double seconds = timed(state, [&] { r.compute(s, detector); });
  const ResponseCounters& n = r.counters();
  per_item(state, "ns_per_point", static_cast<double>(n.penetrating_points), seconds);
  state.counters["penetrating_points"] = static_cast<double>(n.penetrating_points);
  state.counters["border_points"] = static_cast<double>(n.border_points);
  state.counters["propagated_points"] = static_cast<double>(n.propagated_points);
  state.counters["unreached_points"] = static_cast<double>(n.unreached_points);
  state.counters["max_depth"] = n.max_depth;
}

// range: tets per body, self-collision, tet pairs, consistent response, depth in tenths of a
// cell.
void detection(benchmark::State& state) {
  const std::vector<BenchBody> bodies =
      pressed_pair(state.range(0), 0.1 * static_cast<double>(state.range(4)));
  const std::vector<BodyState> s = states(bodies, state.range(1) != 0);
  CollisionDetector detector({0.0, 0, SelfSkip::one_ring, state.range(2) != 0});
  PenaltyResponse r({ResponseMethod::consistent, 1e3});
  const bool respond = state.range(3) != 0;
  const auto run = [&] {
    detector.detect(s);
    if (respond) r.compute(s, detector);
  };
  const double seconds = timed(state, run);
  const double calls =
      static_cast<double>(std::max<benchmark::IterationCount>(state.iterations(), 1));
  state.counters["ms_per_call"] = 1e3 * seconds / calls;  // CPU time
  const DetectionCounters& d = detector.counters();
  state.counters["tets"] = tets_of(s);
  state.counters["vertex_candidates"] = static_cast<double>(d.vertex_candidates);
  state.counters["vertex_tests"] = static_cast<double>(d.vertex_tests);
  state.counters["penetrating_points"] = static_cast<double>(d.penetrating_points);
  state.counters["tet_candidates"] = static_cast<double>(d.tet_candidates);
  state.counters["tet_exact_tests"] = static_cast<double>(d.tet_exact_tests);
  state.counters["intersecting_tet_pairs"] = static_cast<double>(d.intersecting_tet_pairs);
}

constexpr long kBroadSizes[] = {1000, 3000, 10000, 30000, 100000, 300000};

void broad_sizes(benchmark::internal::Benchmark* b) {
  b->ArgName("tets");
  for (long n : kBroadSizes) b->Arg(n);
  b->UseRealTime()->Unit(benchmark::kMillisecond);
}
void brute_sizes(benchmark::internal::Benchmark* b) {
  b->ArgName("tets");
  for (long n : {1000L, 3000L, 10000L}) b->Arg(n);
  b->UseRealTime()->Unit(benchmark::kMillisecond);
}
void narrow_sizes(benchmark::internal::Benchmark* b) {
  b->ArgName("tets");
  for (long n : {1000L, 20000L}) b->Arg(n);
  b->UseRealTime()->Unit(benchmark::kMillisecond);
}

BENCHMARK(broad_phase)->Apply(broad_sizes);
BENCHMARK(broad_phase_hashed)->Apply(broad_sizes);
BENCHMARK(broad_phase_copies)->ArgName("copies")->Arg(1)->Arg(8)->Arg(64)->Arg(200)->UseRealTime();
BENCHMARK(broad_phase_in_turn)->Apply(broad_sizes);
BENCHMARK(broad_phase_brute)->Apply(brute_sizes);
#ifdef ODESTUDY_HAVE_FCL
BENCHMARK(broad_phase_fcl_tree)->Apply(broad_sizes);
BENCHMARK(broad_phase_fcl_hash)->Apply(brute_sizes);
#endif
BENCHMARK(tet_pair_phase)->Apply(broad_sizes);
BENCHMARK(tet_pair_phase_hashed)->Apply(broad_sizes);
BENCHMARK(vertex_in_tet)->Apply(narrow_sizes);
BENCHMARK(tet_tet)->Apply(narrow_sizes);
BENCHMARK(tet_tet_shapes)->Apply(narrow_sizes);
BENCHMARK(tet_tet_shapes_unfiltered)->Apply(narrow_sizes);
BENCHMARK(tet_tet_exact_plain)->Apply(narrow_sizes);
BENCHMARK(tet_tet_exact_shapes)->Apply(narrow_sizes);
#ifdef ODESTUDY_HAVE_CGAL
BENCHMARK(tet_tet_cgal)->Apply(narrow_sizes);
#endif
BENCHMARK(orient3d_ours)->ArgName("general")->Arg(1)->Arg(0)->UseRealTime();
#ifdef ODESTUDY_HAVE_CGAL
BENCHMARK(orient3d_cgal)->ArgName("general")->Arg(1)->Arg(0)->UseRealTime();
#endif
BENCHMARK(response)
    ->ArgNames({"tets", "consistent"})
    ->Args({1000, 0})
    ->Args({1000, 1})
    ->Args({20000, 0})
    ->Args({20000, 1})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(detection)
    ->ArgNames({"tets", "self", "tet_pairs", "respond", "depth_tenths"})
    ->Args({1000, 0, 0, 0, 30})
    ->Args({20000, 0, 0, 0, 30})
    ->Args({20000, 1, 0, 0, 30})
    ->Args({20000, 0, 1, 0, 30})
    ->Args({20000, 0, 0, 1, 30})
    ->Args({20000, 1, 1, 0, 30})
    ->Args({20000, 1, 1, 1, 30})
    ->Args({20000, 0, 0, 0, 5})
    ->Args({20000, 1, 0, 0, 5})
    ->Args({20000, 0, 1, 0, 5})
    ->Args({20000, 1, 1, 0, 5})
    ->Args({20000, 1, 1, 1, 5})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace

}  // namespace odestudy::bench

BENCHMARK_MAIN();
