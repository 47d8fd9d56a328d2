// odestudy mesh: builds the tet mesh of a soft body (mesh/tet_mesh.hpp) and prints its facts;
// --out writes it for ParaView (.vtu or .vtk).
#include <fmt/format.h>

#include <iostream>

#include "app/common.hpp"
#include "odestudy/mesh/tet_mesh.hpp"
#include "odestudy/mesh/tet_quality.hpp"
#include "odestudy/mesh/vtk.hpp"

namespace odestudy::app {

namespace {

struct MeshFlags {
  std::vector<std::string> sets;
  std::string out;
  bool json = false, geometry = false;
};

// --geometry: the mesh itself, for a figure or a viewer without VTK: the vertices [m], whether
// each is of the outer layer and its lumped volume (its mass over the density) [m^3], the tets
// (positively oriented) with their radius ratio, the surface (vertices [m], triangles
// counter-clockwise seen from outside) and each surface vertex's tet and barycentric weights.
nlohmann::json geometry_json(const mesh::TetMesh& m) {
  auto points = [](const std::vector<Eigen::Vector3d>& v) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& x : v) out.push_back({x.x(), x.y(), x.z()});
    return out;
  };
  nlohmann::json radius_ratio = nlohmann::json::array(), embedding = nlohmann::json::array();
  for (const mesh::TetQuality& q : mesh::tet_qualities(m)) radius_ratio.push_back(q.radius_ratio);
  for (const mesh::SurfaceEmbedding& e : m.embedding)
    embedding.push_back({{"tet", e.tet}, {"weights", e.weights}});
  return {
      {"vertices", points(m.vertices)},
      {"in_layer", m.vertex_in_layer},
      {"lumped_volume", m.lumped_volume},
      {"tets", m.tets},
      {"radius_ratio", radius_ratio},
      {"surface", {{"vertices", points(m.surface.vertices)}, {"triangles", m.surface.triangles}}},
      {"embedding", embedding}};
}

nlohmann::json timings_json(const mesh::MeshTimings& t) {
  return {{"surface", t.surface},
          {"points", t.points},
          {"delaunay", t.delaunay},
          {"select", t.select},
          {"finish", t.finish}};
}

nlohmann::json facts_json(const mesh::TetMesh& m, const mesh::MeshFacts& f) {
  const mesh::MeshStats& s = m.stats;
  return {
      {"vertices", f.vertices},
      {"tets", f.tets},
      {"springs", f.springs},
      {"surface_vertices", f.surface_vertices},
      {"surface_triangles", f.surface_triangles},
      {"volume", f.volume},
      {"enclosed_volume", f.enclosed_volume},
      {"density", f.density},
      {"mass", f.mass},
      {"min_tet_volume", f.min_tet_volume},
      {"min_dihedral_deg", f.min_dihedral_deg},
      {"max_aspect", f.max_aspect},
      {"min_radius_ratio", f.min_radius_ratio},
      {"barycentric_min", f.barycentric_min},
      {"barycentric_max", f.barycentric_max},
      {"embedded_surface_vertices", f.embedded_surface_vertices},
      {"seconds", f.seconds},
      {"steiner_points",
       {{"grid_nodes", s.grid_nodes},
        {"inside", s.steiner_inside},
        {"layer", s.steiner_layer},
        {"added_for_surface", s.added_for_surface},
        {"unused", s.unused_points}}},
      {"delaunay_tets", s.delaunay_tets},
      {"dropped_tets",
       {{"outside", s.dropped_outside}, {"slivers", s.dropped_slivers}, {"flat", s.dropped_flat}}},
      {"kept_for_surface", s.kept_for_surface},
      {"phase_seconds", timings_json(m.seconds)},
      {"phase_cpu_seconds", timings_json(m.cpu_seconds)},
  };
}

void print_table(const Parameters& p, const mesh::TetMesh& m, const mesh::MeshFacts& f,
                 const std::string& out) {
  const mesh::MeshStats& s = m.stats;
  const mesh::MeshTimings& t = m.seconds;
  const std::string what =
      p.choice("shape") == "mesh" ? fmt::format("'{}'", p.string("file")) : p.choice("shape");
  fmt::print("tet mesh of {}: spacing {}, layer {} spacing, jitter {}, seed {}, scale {}\n", what,
             p.text("spacing"), p.text("layer"), p.text("jitter"), p.text("seed"), p.text("scale"));
  fmt::print(
      "  vertices    {:>9}  Steiner points: {} inside, {} in the layer, {} added at corners, "
      "{} in no kept tet\n",
      f.vertices, s.steiner_inside, s.steiner_layer, s.added_for_surface, s.unused_points);
  fmt::print(
      "  tets        {:>9}  of {} Delaunay tets: {} outside dropped, {} slivers peeled, {} "
      "kept for the surface\n",
      f.tets, s.delaunay_tets, s.dropped_outside, s.dropped_slivers, s.kept_for_surface);
  fmt::print("  springs     {:>9}  unique tet edges\n", f.springs);
  fmt::print(
      "  surface     {:>9}  vertices ({} triangles), {} embedded, weights in [{:.3g}, {:.3g}]\n",
      f.surface_vertices, f.surface_triangles, f.embedded_surface_vertices, f.barycentric_min,
      f.barycentric_max);
  fmt::print("  volume      {:>9.4g}  m^3 (the surface encloses {:.4g} m^3)\n", f.volume,
             f.enclosed_volume);
  fmt::print("  mass        {:>9.4g}  kg (density {:g} kg/m^3)\n", f.mass, f.density);
  fmt::print(
      "  quality     smallest volume {:.3g} m^3, dihedral angle {:.3g} deg, radius ratio "
      "{:.3g}; largest aspect {:.3g}\n",
      f.min_tet_volume, f.min_dihedral_deg, f.min_radius_ratio, f.max_aspect);
  fmt::print(
      "  time        {:>9.3g}  s (surface {:.3g}, points {:.3g}, Delaunay {:.3g}, select "
      "{:.3g}, the rest {:.3g})\n",
      f.seconds, t.surface, t.points, t.delaunay, t.select, t.finish);
  if (!out.empty()) fmt::print("  written     {}\n", out);
}

int mesh_command(const MeshFlags& f) {
  if (f.geometry && !f.json)
    throw UsageError("--geometry: invalid without --json; accepted: --geometry --json");
  Parameters p(mesh::mesh_parameter_specs());
  try {
    for (const auto& assignment : f.sets) {
      const auto [name, value] = split_assignment(assignment);
      p.set(name, value);
    }
  } catch (const InvalidParameter& e) {
    throw UsageError(fmt::format("--set (mesh): {}", e.what()));
  }
  std::optional<mesh::VtkFormat> format;
  std::unique_ptr<AtomicFile> file;
  if (!f.out.empty()) {
    format = mesh::vtk_format_for(f.out);
    if (!format)
      throw UsageError(fmt::format(
          "--out: invalid value '{}'; accepted: FILE.vtu (VTK XML) or FILE.vtk (legacy VTK)",
          f.out));
    file = std::make_unique<AtomicFile>("--out", f.out);  // fails now if it cannot be written
  }
  mesh::TetMesh m;
  try {
    m = mesh::build_tet_mesh(mesh::mesh_options(p));
  } catch (const mesh::MeshInputError& e) {
    throw UsageError(fmt::format("--set {}={}: {}", e.parameter(), e.value(), e.detail()));
  }
  const mesh::MeshFacts facts = mesh::mesh_facts(m, p.real("density"));
  if (file) {
    mesh::write_vtk(m, *format, file->stream());
    file->commit();
  }
  if (f.json) {
    nlohmann::json j = facts_json(m, facts);
    j["parameters"] = parameters_json(p);
    j["out"] = f.out.empty() ? nlohmann::json() : nlohmann::json(f.out);
    if (f.geometry) j["geometry"] = geometry_json(m);
    std::cout << j.dump(2) << "\n";
  } else {
    print_table(p, m, facts, f.out);
  }
  return 0;
}

}  // namespace

Action add_mesh(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "mesh", "Build the tet mesh of a soft body (Steiner points, Delaunay) and print its facts");
  auto f = std::make_shared<MeshFlags>();
  cmd->add_option("--set", f->sets,
                  "Mesher parameter name=value (repeatable; see `odestudy list`): shape, file, "
                  "scale, spacing, layer, jitter, seed, density, min_radius_ratio, "
                  "cover_surface, max_grid_nodes");
  cmd->add_option("--out", f->out, "Write the tet mesh for ParaView: FILE.vtu or FILE.vtk");
  cmd->add_flag("--json", f->json, "Machine-readable output on stdout");
  cmd->add_flag("--geometry", f->geometry,
                "With --json: add the mesh itself (vertices, tets, surface, anchoring weights)");
  return [f]() { return mesh_command(*f); };
}

}  // namespace odestudy::app
