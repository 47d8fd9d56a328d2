// The mesher's cost (mesh/tet_mesh.hpp): one build_tet_mesh of the built-in sphere at a
// spacing chosen for about 1k, 10k and 100k kept tets, by phase. Counters: tets, vertices,
// springs, tets per second, and each phase's share of the total time, summed over the
// iterations:
//   surface_share    checking the surface and building its AABB tree (CGAL)
//   points_share     the Steiner grid: a distance and an inside query per node (CGAL AABB)
//   delaunay_share   the Delaunay tetrahedralization and the location of the surface
//                    vertices (CGAL Delaunay_triangulation_3)
//   select_share     the centroid test of every Delaunay tet (CGAL AABB queries)
//   finish_share     anchoring, sliver peeling, compaction, edges and volumes (own code)
#include <benchmark/benchmark.h>

#include <cmath>

#include "odestudy/mesh/tet_mesh.hpp"

namespace {

using odestudy::mesh::MeshOptions;
using odestudy::mesh::TetMesh;

// The default sphere keeps about 2.9 / s^3 tets at spacing s (measured: 5.2e4 at s = 0.0385 ...
// see bench/README.md), so s = (2.9 / tets)^(1/3).
constexpr double kTetsPerInverseCube = 2.9;

void BM_MeshSphere(benchmark::State& state) {
  MeshOptions o;
  o.spacing = std::cbrt(kTetsPerInverseCube / static_cast<double>(state.range(0)));
  double surface = 0, points = 0, delaunay = 0, select = 0, finish = 0, total = 0;
  TetMesh m;
  for (auto _ : state) {
    m = odestudy::mesh::build_tet_mesh(o);
    surface += m.seconds.surface;
    points += m.seconds.points;
    delaunay += m.seconds.delaunay;
    select += m.seconds.select;
    finish += m.seconds.finish;
    total += m.seconds.total;
    benchmark::DoNotOptimize(m.tets.data());
  }
  const auto tets = static_cast<double>(m.tets.size());
  state.counters["spacing"] = o.spacing;
  state.counters["tets"] = tets;
  state.counters["vertices"] = static_cast<double>(m.vertices.size());
  state.counters["springs"] = static_cast<double>(m.edges.size());
  state.counters["delaunay_tets"] = static_cast<double>(m.stats.delaunay_tets);
  state.counters["tets_per_second"] = benchmark::Counter(
      tets * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["surface_share"] = surface / total;
  state.counters["points_share"] = points / total;
  state.counters["delaunay_share"] = delaunay / total;
  state.counters["select_share"] = select / total;
  state.counters["finish_share"] = finish / total;
}
BENCHMARK(BM_MeshSphere)
    ->ArgName("tets")
    ->Arg(1'000)
    ->Arg(10'000)
    ->Arg(100'000)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
