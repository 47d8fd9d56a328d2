// The mesher's cost (mesh/tet_mesh.hpp): one build_tet_mesh of the built-in sphere at a
// spacing chosen for about 1k, 10k and 100k kept tets, by phase. Counters: tets, vertices,
// springs, tets per second, and each phase's share of the total CPU time of the meshing
// thread (TetMesh::cpu_seconds, steadier than wall time on a loaded machine), summed over the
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

// The default sphere (layer one spacing) keeps about 28.8 (1 + 0.651 s)^3 / s^3 tets at
// spacing s: the body of radius ~1 + 0.65 s over the volume per tet, fitted to 12955 tets at
// s = 0.1426 and 112672 at s = 0.0662. Inverted: s = 1 / ((tets / 28.8)^(1/3) - 0.651).
double spacing_for(double tets) {
  return 1.0 / (std::cbrt(tets / 28.8) - 0.651);
}

void BM_MeshSphere(benchmark::State& state) {
  MeshOptions o;
  o.spacing = spacing_for(static_cast<double>(state.range(0)));
  double surface = 0, points = 0, delaunay = 0, select = 0, finish = 0, total = 0;
  TetMesh m;
  for (auto _ : state) {
    m = odestudy::mesh::build_tet_mesh(o);
    const odestudy::mesh::MeshTimings& t = m.cpu_seconds;
    surface += t.surface;
    points += t.points;
    delaunay += t.delaunay;
    select += t.select;
    finish += t.finish;
    total += t.total();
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
