// `odestudy mesh` as a user meets it: the facts as JSON and as a table, a user's surface file,
// the VTK output, and every bad input refused with exit code 2 and one line naming the flag.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <numbers>

#include "cli_run.hpp"
#include "mesh_fixtures.hpp"
#include "odestudy/mesh/surface_io.hpp"

namespace odestudy {
namespace {

using nlohmann::json;
using testing::TempDir;

int lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

const char* kFactKeys[] = {"vertices",
                           "tets",
                           "springs",
                           "surface_vertices",
                           "surface_triangles",
                           "volume",
                           "enclosed_volume",
                           "density",
                           "mass",
                           "min_tet_volume",
                           "min_dihedral_deg",
                           "max_aspect",
                           "barycentric_min",
                           "barycentric_max",
                           "embedded_surface_vertices",
                           "seconds"};

void expect_consistent_facts(const json& j) {
  for (const char* key : kFactKeys) EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_GT(j["tets"].get<long>(), 0);
  EXPECT_GT(j["springs"].get<long>(), j["vertices"].get<long>());
  EXPECT_EQ(j["embedded_surface_vertices"], j["surface_vertices"]);
  EXPECT_DOUBLE_EQ(j["mass"].get<double>(), j["density"].get<double>() * j["volume"].get<double>());
  EXPECT_GT(j["min_tet_volume"].get<double>(), 0.0);
  EXPECT_GE(j["barycentric_min"].get<double>(), -1e-12);
  EXPECT_LE(j["barycentric_max"].get<double>(), 1.0 + 1e-12);
  EXPECT_GT(j["volume"].get<double>(), j["enclosed_volume"].get<double>());  // the layer
}

TEST(MeshCli, DefaultSphereAsJson) {
  const auto o = testing::run_cli("mesh --set shape=sphere --json");
  ASSERT_EQ(o.code, 0) << o.err;
  const json j = json::parse(o.out);
  expect_consistent_facts(j);
  // The frequency-6 icosahedral sphere of the default spacing 0.2: 362 vertices, 720 triangles,
  // its inscribed volume within 2 % of 4 pi / 3.
  EXPECT_EQ(j["surface_vertices"], 362);
  EXPECT_EQ(j["surface_triangles"], 720);
  EXPECT_NEAR(j["enclosed_volume"].get<double>(), 4 * std::numbers::pi / 3, 0.02 * 4.19);
  EXPECT_EQ(j["parameters"]["spacing"], 0.2);
  EXPECT_EQ(j["density"], 1000.0);
}

// --geometry adds the mesh itself: as many vertices, tets and triangles as the facts count;
// the tets positively oriented, their volumes summing to "volume"; each surface vertex equal
// to the weighted sum of its tet's corners (the anchoring), to round-off on a 0.2 m body.
TEST(MeshCli, GeometryIsTheMeshItself) {
  const auto o =
      testing::run_cli("mesh --set shape=box --set scale=0.1 --set spacing=0.35 --json --geometry");
  ASSERT_EQ(o.code, 0) << o.err;
  const json j = json::parse(o.out);
  const json& g = j["geometry"];
  ASSERT_EQ(g["vertices"].size(), j["vertices"].get<std::size_t>());
  ASSERT_EQ(g["in_layer"].size(), g["vertices"].size());
  ASSERT_EQ(g["tets"].size(), j["tets"].get<std::size_t>());
  ASSERT_EQ(g["radius_ratio"].size(), g["tets"].size());
  ASSERT_EQ(g["surface"]["triangles"].size(), j["surface_triangles"].get<std::size_t>());
  ASSERT_EQ(g["surface"]["vertices"].size(), j["surface_vertices"].get<std::size_t>());
  ASSERT_EQ(g["embedding"].size(), g["surface"]["vertices"].size());
  auto point = [&](const json& p) {
    return Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
  };
  auto vertex = [&](const json& i) { return point(g["vertices"][i.get<std::size_t>()]); };
  double sum = 0.0;
  for (const json& t : g["tets"]) {
    const double v = (vertex(t[1]) - vertex(t[0]))
                         .cross(vertex(t[2]) - vertex(t[0]))
                         .dot(vertex(t[3]) - vertex(t[0])) /
                     6.0;
    EXPECT_GT(v, 0.0) << t;
    sum += v;
  }
  EXPECT_NEAR(sum, j["volume"].get<double>(), 1e-12 * sum);
  for (std::size_t s = 0; s < g["embedding"].size(); ++s) {
    const json& e = g["embedding"][s];
    const json& t = g["tets"][e["tet"].get<std::size_t>()];
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    for (int k = 0; k < 4; ++k) x += e["weights"][k].get<double>() * vertex(t[k]);
    EXPECT_LE((x - point(g["surface"]["vertices"][s])).norm(), 1e-14) << s;
  }
  const auto bare = testing::run_cli("mesh --geometry");
  EXPECT_EQ(bare.code, 2);
  EXPECT_NE(bare.err.find("--geometry"), std::string::npos) << bare.err;
}

TEST(MeshCli, UserOffFileAsJsonAndAsTable) {
  TempDir dir("cli_off");
  const mesh::TriangleMesh torus =
      mesh::checked_surface(mesh::torus_surface(2.0, 0.7, 0.3), "", "");
  const std::string path = testing::write_file(dir.file("ring.off"), torus, mesh::write_off);
  const std::string args = "mesh --set shape=mesh --set file=" + path + " --set spacing=0.3";
  const auto o = testing::run_cli(args + " --json");
  ASSERT_EQ(o.code, 0) << o.err;
  const json j = json::parse(o.out);
  expect_consistent_facts(j);
  EXPECT_EQ(j["surface_vertices"].get<std::size_t>(), torus.vertices.size());
  EXPECT_EQ(j["surface_triangles"].get<std::size_t>(), torus.triangles.size());
  const double v = mesh::enclosed_volume(torus);
  EXPECT_NEAR(j["enclosed_volume"].get<double>(), v, 1e-14 * v);
  EXPECT_EQ(j["parameters"]["file"], path);

  const auto table = testing::run_cli(args);
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_TRUE(contains(table.out, "tet mesh of '" + path + "'")) << table.out;
  EXPECT_TRUE(contains(table.out, fmt::format("  tets        {:>9}", j["tets"].get<long>())))
      << table.out;
}

TEST(MeshCli, BinaryStlFileAndScale) {
  TempDir dir("cli_stl");
  const mesh::TriangleMesh box = mesh::box_surface({50, 20, 10}, 10);  // millimetres
  const std::string path = testing::write_file(dir.file("part.STL"), box, mesh::write_stl_binary);
  const auto o = testing::run_cli("mesh --set shape=mesh --set file=" + path +
                                  " --set spacing=8 --set scale=0.001 --json");
  ASSERT_EQ(o.code, 0) << o.err;
  const json j = json::parse(o.out);
  expect_consistent_facts(j);
  EXPECT_NEAR(j["enclosed_volume"].get<double>(), 100e-3 * 40e-3 * 20e-3, 1e-12);
}

TEST(MeshCli, WritesVtuAndVtkCompletely) {
  TempDir dir("cli_vtk");
  for (const char* name : {"body.vtu", "body.vtk"}) {
    const std::string path = dir.file(name);
    const auto o = testing::run_cli("mesh --set spacing=0.3 --out " + path + " --json");
    ASSERT_EQ(o.code, 0) << o.err;
    const long tets = json::parse(o.out)["tets"].get<long>();
    std::ifstream in(path);
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    if (std::string(name).ends_with(".vtu")) {
      EXPECT_TRUE(contains(text, fmt::format("NumberOfCells=\"{}\"", tets)));
      EXPECT_TRUE(text.ends_with("</VTKFile>\n"));
    } else {
      EXPECT_TRUE(contains(text, fmt::format("CELLS {} {}\n", tets, 5 * tets)));
    }
  }
  for (const auto& entry : std::filesystem::directory_iterator(dir.file("")))
    EXPECT_FALSE(contains(entry.path().string(), ".tmp.")) << entry.path();
}

// Each bad input: exit 2, one line on stderr, naming the flag, the value and what is wrong.
struct BadInput {
  std::string label;
  std::string args;      // after "mesh"; FILE is replaced by the prepared file's path
  std::string expected;  // a part of the message
};

TEST(MeshCli, BadInputsExit2WithOneLine) {
  TempDir dir("cli_bad");
  using namespace testing;
  auto off = [&](const std::string& name, const mesh::TriangleMesh& s) {
    return write_file(dir.file(name), s, mesh::write_off);
  };
  const std::string open = off("open.off", open_box());
  const std::string flipped = off("flipped.off", flipped_box());
  const std::string crossing = off("crossing.off", overlapping_boxes());
  const std::string edge = off("edge.off", boxes_sharing_an_edge());
  const std::string corner = off("corner.off", boxes_sharing_a_corner());
  const std::string garbage = dir.file("garbage.off");
  std::ofstream(garbage) << "this is not an OFF file\n";
  const std::string empty = dir.file("empty.stl");
  std::ofstream{empty};
  const std::string no_faces = dir.file("nofaces.off");
  std::ofstream(no_faces) << "OFF\n0 0 0\n";
  const std::string folder = dir.file("folder.obj");
  std::filesystem::create_directory(folder);
  const std::string ply = dir.file("body.ply");
  std::ofstream(ply) << "ply\n";
  const std::string missing = dir.file("missing.off");
  const std::string mesh = "--set shape=mesh --set file=";
  const std::vector<BadInput> cases = {
      {"missing", mesh + missing, "--set file=" + missing + ": no such file"},
      {"directory", mesh + folder, "--set file=" + folder + ": is a directory"},
      {"unreadable", mesh + garbage, "--set file=" + garbage + ": unreadable as off: "},
      {"empty file", mesh + empty, "--set file=" + empty + ": empty: the file has no data"},
      {"no triangles", mesh + no_faces, "--set file=" + no_faces + ": empty: no triangles"},
      {"unknown format", mesh + ply,
       "--set file=" + ply + ": unknown format '.ply'; accepted: .off, .obj, .stl"},
      {"open", mesh + open, "--set file=" + open + ": not closed: 3 boundary edges"},
      {"inconsistently oriented", mesh + flipped,
       "--set file=" + flipped + ": not consistently oriented: 3 edges"},
      {"self-intersecting", mesh + crossing, "--set file=" + crossing + ": self-intersecting: "},
      {"non-manifold edge", mesh + edge,
       "--set file=" + edge + ": not a 2-manifold: 1 edge in more than two triangles"},
      {"non-manifold vertex", mesh + corner, "joins 2 separate fans"},
      {"no file", "--set shape=mesh", "--set shape=mesh: needs the surface: --set file=PATH"},
      {"file with a built-in", "--set file=" + open, "a file needs shape=mesh"},
      {"bad value", "--set spacing=-1",
       "--set (mesh): parameter spacing: invalid value '-1'; accepted: a finite real number > 0"},
      {"unknown parameter", "--set size=2", "--set (mesh): unknown parameter 'size'; accepted: "},
      {"unknown shape", "--set shape=cone", "accepted: one of sphere, box, torus, mesh"},
      {"no layer, no cover", "--set layer=0 --set cover_surface=false",
       "--set layer=0: surface vertex 0 at "},
      {"huge grid", "--set spacing=0.0001",
       "--set spacing=0.0001: the Steiner grid over the bounding box 2 x 2 x 2 (grown"},
      {"bad output name", "--out mesh.txt",
       "--out: invalid value 'mesh.txt'; accepted: FILE.vtu (VTK XML) or FILE.vtk"},
      {"unwritable output", "--out /nonexistent/dir/m.vtu",
       "--out: cannot write '/nonexistent/dir/m.vtu'"},
  };
  for (const BadInput& c : cases) {
    const auto o = testing::run_cli("mesh " + c.args);
    EXPECT_EQ(o.code, 2) << c.label << ": " << o.err;
    EXPECT_EQ(lines(o.err), 1) << c.label << ": " << o.err;
    EXPECT_TRUE(o.out.empty()) << c.label;
    EXPECT_TRUE(o.err.starts_with("odestudy: error: --")) << c.label << ": " << o.err;
    EXPECT_TRUE(contains(o.err, c.expected)) << c.label << ": " << o.err;
  }
}

TEST(MeshCli, ListShowsTheMesherParameters) {
  const auto o = testing::run_cli("list --json");
  ASSERT_EQ(o.code, 0) << o.err;
  const json j = json::parse(o.out);
  ASSERT_TRUE(j.contains("mesh"));
  for (const char* name : {"shape", "file", "scale", "spacing", "layer", "jitter", "seed",
                           "density", "min_radius_ratio", "cover_surface", "max_grid_nodes"})
    EXPECT_TRUE(j["mesh"]["parameters"].contains(name)) << name;
  const auto table = testing::run_cli("list");
  EXPECT_TRUE(contains(table.out, "odestudy mesh")) << table.out;
}

}  // namespace
}  // namespace odestudy
