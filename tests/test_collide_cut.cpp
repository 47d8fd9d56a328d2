// The collisions page's picture (analysis/collide.hpp, collide_cut; `odestudy collide --cut`):
// one state of the slab scene with both responses evaluated on it. Its forces are those of the
// contact module at that state (rebuilt from the cut's own parameters and positions), the naive
// response pushes the sphere's points in the cut both up and down where the consistent one
// pushes them one way, the file is written complete beside unchanged rows, and bad input
// exits 2 with no file.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "cli_run.hpp"
#include "odestudy/analysis/collide.hpp"
#include "odestudy/problems/registry.hpp"
#include "odestudy/problems/softbodies/softbodies.hpp"

namespace odestudy {
namespace {

namespace fs = std::filesystem;
using namespace odestudy::testing;

std::unique_ptr<SoftBodies> rebuild(const CollideCut& cut, const std::string& response) {
  std::vector<std::string> sets;
  for (const auto& [name, value] : cut.parameters)
    sets.push_back(name + "=" + (name == "response" ? response : value));
  std::unique_ptr<Problem> p = make_problem("softbodies", sets);
  auto* s = dynamic_cast<SoftBodies*>(p.get());
  if (s == nullptr) return nullptr;
  p.release();
  return std::unique_ptr<SoftBodies>(s);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

fs::path scratch_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(CollideCut, ForcesAreTheContactModulesAndOnlyTheNaiveOnesPointBothWays) {
  const CollideCut cut = collide_cut(true);
  ASSERT_GT(cut.step, 0);  // the sphere starts above the slab: the deepest state is later
  ASSERT_GT(cut.depth_below_top, 0.0);
  const Eigen::Map<const Vec> x(cut.positions.data(),
                                static_cast<Eigen::Index>(cut.positions.size()));
  std::map<std::string, std::size_t> seen;
  for (const char* response : {"naive", "consistent"}) {
    const auto s = rebuild(cut, response);
    ASSERT_NE(s, nullptr);
    ASSERT_EQ(s->dofs(), x.size());
    // Every contact of the module within the cut's slab of space is a point of the cut, with
    // the module's very numbers.
    for (const ContactForce& c : s->contact().contacts_at(x).contacts()) {
      const Vec3 p = x.segment<3>(3 * s->contact().particle(c.body_p, c.vertex));
      if (std::abs(p.y() - cut.plane_y) > cut.half_width) continue;
      const CutPoint* point = nullptr;
      for (const CutPoint& q : cut.points)
        if (q.body == c.body_p && q.vertex == c.vertex) point = &q;
      ASSERT_NE(point, nullptr) << response << " body " << c.body_p << " vertex " << c.vertex;
      const auto& f = std::string(response) == "naive" ? point->naive : point->consistent;
      ASSERT_TRUE(f.has_value());
      EXPECT_EQ(f->resolved, c.resolved);
      EXPECT_EQ(f->depth, c.depth);
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(f->force[k], c.force[k]);
        EXPECT_EQ(f->direction[k], c.direction[k]);
        EXPECT_EQ(point->position[k], p[k]);
      }
      ++seen[response];
    }
  }
  // Both responses see the same penetrating points (the detection does not depend on them).
  EXPECT_EQ(seen["naive"], cut.points.size());
  EXPECT_EQ(seen["consistent"], cut.points.size());
  // The notes' picture, measured: in the naive field the sphere's points in the cut are pushed
  // up and down (the nearest surface switches at the slab's midplane), in the consistent field
  // all one way.
  EXPECT_GT(cut.naive_signs.up, 0);
  EXPECT_GT(cut.naive_signs.down, 0);
  EXPECT_GT(cut.consistent_signs.up, 0);
  EXPECT_EQ(cut.consistent_signs.down, 0);
  // The geometry: both bodies are cut by the plane through the sphere's centre.
  ASSERT_EQ(cut.polygons.size(), 2u);
  EXPECT_FALSE(cut.polygons[0].empty());
  EXPECT_FALSE(cut.polygons[1].empty());
  EXPECT_FALSE(cut.midsurface.empty());
}

// A sphere far above the slab at rest: nothing touches, so the run is quick; the rows are the
// bytes of the same command without --cut, and the file is complete JSON, the same with
// --jobs 2.
TEST(CollideCut, CutFileBesideUnchangedRows) {
  const fs::path dir = scratch_dir("odestudy_collide_cut");
  const std::string base = "collide --quick --json --scene slab --set speed=0 --set gap=0.2";
  const CliOutcome plain = run_cli(base);
  ASSERT_EQ(plain.code, 0) << plain.err;
  const fs::path file = dir / "cut.json";
  const CliOutcome with = run_cli(base + " --cut " + file.string());
  ASSERT_EQ(with.code, 0) << with.err;
  EXPECT_EQ(with.out, plain.out);
  const auto j = nlohmann::json::parse(slurp(file));
  for (const char* field : {"step", "t", "plane_y", "half_width", "midplane_z", "polygons",
                            "midsurface", "points", "force_signs", "parameters", "positions"})
    EXPECT_TRUE(j.contains(field)) << field;
  EXPECT_EQ(j.at("parameters").at("gap"), "0.2");
  EXPECT_EQ(j.at("step"), 0);  // no contact: the initial state
  const fs::path parallel = dir / "cut_jobs.json";
  const CliOutcome jobs = run_cli(base + " --jobs 2 --cut " + parallel.string());
  ASSERT_EQ(jobs.code, 0) << jobs.err;
  EXPECT_EQ(slurp(parallel), slurp(file));
  fs::remove_all(dir);
}

TEST(CollideCut, BadInputExits2WithNoFile) {
  const fs::path dir = scratch_dir("odestudy_collide_cut_bad");
  const fs::path file = dir / "cut.json";
  for (const char* args :
       {"--scene press --set thickness=9", "--scene stack", "--set scene=pair"}) {
    const CliOutcome o =
        run_cli(std::string("collide --quick ") + args + " --cut " + file.string());
    EXPECT_EQ(o.code, 2) << args << ": " << o.err;
    EXPECT_FALSE(fs::exists(file)) << args;
  }
  const CliOutcome o =
      run_cli("collide --quick --scene press --cut " + (dir / "no" / "c.json").string());
  EXPECT_EQ(o.code, 2) << o.err;
  EXPECT_NE(o.err.find("--cut"), std::string::npos) << o.err;
  EXPECT_TRUE(fs::is_empty(dir));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace odestudy
