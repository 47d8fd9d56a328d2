#include "odestudy/analysis/collide.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "odestudy/analysis/driver.hpp"
#include "odestudy/integrators/registry.hpp"
#include "odestudy/integrators/sundials/cvode.hpp"
#include "odestudy/problems/registry.hpp"
#include "odestudy/problems/softbodies/softbodies.hpp"

namespace odestudy {

namespace {

using Eigen::Index;

struct Setup {
  std::vector<std::string> sets;
  double t_end = 0.0;
};

// The scenes as the study runs them: undamped (kd = 0, so that an energy change is the
// method's), the bodies meeting once by t_end.
Setup setup(const std::string& scene, const std::string& method, bool quick,
            const std::vector<std::string>& sets) {
  Setup s;
  const double spacing = quick ? 0.03 : 0.02;
  s.sets = {"scene=" + scene, "response=" + method, "kd=0", fmt::format("spacing={}", spacing)};
  if (scene == "pair") {
    s.sets.push_back("speed=2");
    s.t_end = 0.04;
  } else if (scene == "slab") {
    // Three mesh cells thick: a sphere edge from a penetrating to a free point then crosses the
    // face it entered by, not both (a slab one or two edges thick is crossed whole, and both
    // responses tunnel). Hit fast enough that the naive response's points pass the midplane
    // within the contact and are pushed on through, slow enough that the penalty stops the
    // consistent one: 8 m/s x spacing / 3 cm. At a relative depth delta = d / (t/2) the
    // penalty's pressure k d / spacing^2 = 1.5 E delta does not depend on the spacing, the area
    // in contact ~ 2 pi R d does, so its work up to delta grows as spacing^2 and the speed that
    // reaches delta as the spacing (the sweep, README "odestudy collide").
    s.sets.push_back(fmt::format("speed={}", quick ? 8.0 : 8.0 * 2.0 / 3.0));
    s.sets.push_back(fmt::format("thickness={}", 3 * spacing));
    s.t_end = 0.04;
  } else if (scene == "press") {
    s.t_end = 0.02;
  } else {
    s.sets.push_back("speed=2");
    s.t_end = 0.06;
  }
  for (const std::string& a : sets) {
    const std::string key = split_assignment(a).first;
    if (key == "scene" || key == "response")
      throw InvalidParameter(fmt::format(
          "{}: set by the study (--scene, and both responses are run); accepted: any other "
          "softbodies parameter",
          key));
    s.sets.push_back(a);
  }
  return s;
}

std::unique_ptr<SoftBodies> build(const Setup& s) {
  std::unique_ptr<Problem> p = make_problem("softbodies", s.sets);
  auto& bodies = dynamic_cast<SoftBodies&>(*p);  // the registry's entry makes a SoftBodies
  p.release();
  return std::unique_ptr<SoftBodies>(&bodies);
}

// omega^2 <= max_p (4 sum of the linear stiffnesses at p + 4 k_contact) / m_p (Gershgorin on
// M^-1 K: a spring's row sum is 2 k, both ends; the 4 covers a contact's reactions too).
double stable_step(const SoftBodies& s) {
  std::vector<double> k(static_cast<std::size_t>(s.particles()), 0.0);
  for (const NetworkSpring& sp : s.springs()) {
    k[static_cast<std::size_t>(sp.i)] += sp.spring.k();
    k[static_cast<std::size_t>(sp.j)] += sp.spring.k();
  }
  double omega2 = 0.0;
  for (Index p = 0; p < s.particles(); ++p)
    omega2 = std::max(omega2,
                      4.0 * (k[static_cast<std::size_t>(p)] + s.facts().k_contact) / s.masses()[p]);
  return 0.5 * 2.0 / std::sqrt(omega2);
}

// A scene ready to run: the problem and its step count at the stable step.
struct Prepared {
  Setup setup;
  std::unique_ptr<SoftBodies> problem;
  long steps = 0;
  double dt() const { return setup.t_end / static_cast<double>(steps); }
  // Velocity Verlet over the scene at dt(), observe after every step.
  RunResult run(const Observer& observe) const {
    auto integrator = make_integrator("velocity-verlet");
    return integrate(*problem, *integrator, RunSpec{0.0, setup.t_end, steps}, observe);
  }
};

Prepared prepare(const std::string& scene, const std::string& method, bool quick,
                 const std::vector<std::string>& sets) {
  Prepared p{setup(scene, method, quick, sets), nullptr, 0};
  p.problem = build(p.setup);
  p.steps = static_cast<long>(std::ceil(p.setup.t_end / stable_step(*p.problem)));
  return p;
}

Vec contact_force(const SoftBodies& s, const Vec& y) {
  Vec f = Vec::Zero(s.dofs());
  s.contact().add_force(0.0, y.head(s.dofs()), y.tail(s.dofs()), f);
  return f;
}

// The slab's midsurface: the mean height of each column of its vertices (the same rest x, y
// on its structured grid).
class Midsurface {
 public:
  explicit Midsurface(const SoftBodies& s) {
    const auto& slab = s.contact().bodies()[1];
    const Vec x = s.initial_state();
    const Index n = static_cast<Index>(slab.mesh->vertex_count());
    for (Index v = 0; v < n; ++v) {
      const Vec3 p = x.segment<3>(3 * (slab.first + v));
      lo_ = std::min(lo_, std::min(p.x(), p.y()));
      hi_ = std::max(hi_, std::max(p.x(), p.y()));
    }
    // The slab's cells: its side over the cell count the structured mesh rounded to.
    const double side = hi_ - lo_;
    cell_ = side / std::max(1.0, std::round(side / s.parameters().real("spacing")));
    for (Index v = 0; v < n; ++v)
      columns_[key(x.segment<3>(3 * (slab.first + v)))].push_back(slab.first + v);
  }
  // The midsurface height at the column nearest to (x, y) at state y, or none outside the slab.
  std::optional<double> at(const Vec& y, double px, double py) const {
    if (px < lo_ || px > hi_ || py < lo_ || py > hi_) return std::nullopt;
    const auto it = columns_.find(key(Vec3(px, py, 0.0)));
    if (it == columns_.end()) return std::nullopt;
    double z = 0.0;
    for (Index q : it->second) z += y[3 * q + 2];
    return z / static_cast<double>(it->second.size());
  }
  // (mean x, mean z) at state y of each column in the row nearest to py, in x's order.
  std::vector<std::array<double, 2>> row(const Vec& y, double py) const {
    std::vector<std::array<double, 2>> out;
    const long j = key(Vec3(lo_, py, 0.0)).second;
    for (const auto& [k, column] : columns_) {  // ordered by (i, j)
      if (k.second != j) continue;
      double x = 0.0, z = 0.0;
      for (Index q : column) {
        x += y[3 * q];
        z += y[3 * q + 2];
      }
      const double n = static_cast<double>(column.size());
      out.push_back({x / n, z / n});
    }
    return out;
  }

 private:
  std::pair<long, long> key(const Vec3& p) const {
    return {std::lround((p.x() - lo_) / cell_), std::lround((p.y() - lo_) / cell_)};
  }
  std::map<std::pair<long, long>, std::vector<Index>> columns_;
  double lo_ = HUGE_VAL, hi_ = -HUGE_VAL, cell_ = 1.0;
};

// The sphere vertices on the slab's far side at state y: below its deformed midsurface and
// not inside it (no contact of the sphere in one of its tets, counted as the response counts
// penetration: an inverted tet holds no volume). A vertex inside the slab's lower half is not
// through it: the consistent force there still points back up.
long tunnelled_points(const SoftBodies& s, const Midsurface& mid, const Vec& y) {
  const auto& sphere = s.contact().bodies()[0];
  std::vector<char> inside(sphere.mesh->vertex_count(), 0);
  for (const ContactForce& c : s.contact().contacts_at(y.head(s.dofs())).contacts())
    if (c.body_p == 0 && c.body_q == 1 && !c.inverted) inside[c.vertex] = 1;
  long through = 0;
  for (std::size_t v = 0; v < inside.size(); ++v) {
    const Vec3 p = y.segment<3>(3 * (sphere.first + static_cast<Index>(v)));
    const auto z = mid.at(y, p.x(), p.y());
    if (z && p.z() < *z && !inside[v]) ++through;
  }
  return through;
}

// The deepest a sphere vertex in contact with the slab lies below the slab's deformed top at
// state y (its column's midsurface plus half the thickness), none without such a contact. Past
// half the thickness the vertex has crossed the midsurface, where the naive closest surface
// point switches to the far face.
std::optional<double> depth_below_top(const SoftBodies& s, const Midsurface& mid, const Vec& y) {
  std::optional<double> deepest;
  for (const ContactForce& c : s.contact().contacts_at(y.head(s.dofs())).contacts()) {
    if (c.body_p != 0 || c.body_q != 1) continue;
    const Vec3 p = y.segment<3>(3 * s.contact().particle(0, c.vertex));
    const auto z_mid = mid.at(y, p.x(), p.y());
    if (!z_mid) continue;
    const double below = *z_mid + 0.5 * s.facts().thickness - p.z();
    if (!deepest || below > *deepest) deepest = below;
  }
  return deepest;
}

}  // namespace

// The two sides of a scene's contact: the first body against the others, or a single body's
// halves left and right of its rest centre (the U's arms).
std::vector<char> collide_contact_sides(const SoftBodies& s) {
  const auto& bodies = s.contact().bodies();
  std::vector<char> side(static_cast<std::size_t>(s.particles()), 1);
  if (bodies.size() > 1) {
    for (std::size_t v = 0; v < bodies[0].mesh->vertex_count(); ++v)
      side[static_cast<std::size_t>(bodies[0].first) + v] = 0;
    return side;
  }
  const Vec& x = s.rest_positions();
  double mean = 0.0;
  for (Index p = 0; p < s.particles(); ++p) mean += x[3 * p] / static_cast<double>(s.particles());
  for (Index p = 0; p < s.particles(); ++p) side[static_cast<std::size_t>(p)] = x[3 * p] >= mean;
  return side;
}

namespace {

double depth_error(const SoftBodies& s) {
  const Vec y = s.initial_state();
  const SceneFacts& f = s.facts();
  const auto& block = s.contact().bodies()[0];
  double worst = 0.0;
  for (const ContactForce& c : s.contact().contacts_at(y.head(s.dofs())).contacts()) {
    if (c.body_p != 0 || c.body_q != 1) continue;
    const double truth = f.top_z - y[3 * (block.first + c.vertex) + 2];
    const double d = c.resolved ? c.depth : 0.0;
    worst = std::max(worst, std::abs(d - truth) / f.pressed_depth);
  }
  return worst;
}

// The energy gained over one bounce: E when the bodies have parted, over E before they met. E
// (kinetic, springs, gravity) has no term for the penalty's stored energy, which is zero at
// both ends only when no point penetrates; so E is taken at the first step after contact with
// no penetrating point at which the two sides move apart (collide_separating: a step without
// penetration in mid-approach, between one contact point leaving and the next arriving, is
// no bounce), and the run goes on past t_end (up to kPartingCap t_end) until then.
// None when the scene starts in contact (press) or the bodies do not part.
constexpr double kPartingCap = 4.0;

EnergyGain energy_gain(const SoftBodies& s, double h, double t_end) {
  EnergyGain g;
  g.dt = h;
  g.gain = NAN;
  g.t_parted = NAN;
  const std::vector<char> side = collide_contact_sides(s);
  const auto penetrating = [&](const Vec& y) { return collide_penetrating(s, y); };
  const Vec y0 = s.initial_state();
  if (penetrating(y0)) return g;
  const double e0 = *s.energy(y0);
  auto integrator = make_integrator("velocity-verlet");
  SteppedRun run(s, *integrator, 0.0, h, y0);
  const long cap = std::lround(kPartingCap * t_end / h);
  bool met = false;
  while (run.step() < cap && run.advance(1) == 1) {
    if (penetrating(run.y())) {
      met = true;
    } else if (met && collide_separating(s, side, run.y())) {
      g.gain = (*s.energy(run.y()) - e0) / e0;
      g.t_parted = run.t();
      return g;
    }
  }
  return g;
}

long cvode_failures(const SoftBodies& s, double t_end, std::string& status) {
  const IntegratorEntry* e = find_integrator("cvode-bdf");
  auto integrator = e->make(Parameters(e->options));
  const RunResult r = integrate(s, *integrator, RunSpec{0.0, t_end, 10});
  if (r.status != RunStatus::ok) status = "cvode-bdf: " + r.message;
  return dynamic_cast<const CvodeIntegrator&>(*integrator).solver_counters().error_test_failures;
}

// The polygons (x, z) in which the plane y = y0 cuts the tets of body b at positions x: the
// crossings of the edges whose ends lie on either side, and the vertices on the plane, sorted
// by angle about their centroid (a plane cuts a tet in a triangle or a quadrilateral).
std::vector<std::vector<std::array<double, 2>>> tet_cut(const BodyContact& contact, std::uint32_t b,
                                                        const Vec& x, double y0) {
  std::vector<std::vector<std::array<double, 2>>> polygons;
  for (const auto& tet : contact.bodies()[b].mesh->tets()) {
    std::array<Vec3, 4> p;
    std::array<double, 4> d{};
    for (int a = 0; a < 4; ++a) {
      p[a] = x.segment<3>(3 * contact.particle(b, tet[a]));
      d[a] = p[a].y() - y0;
    }
    if (*std::min_element(d.begin(), d.end()) >= 0.0 ||
        *std::max_element(d.begin(), d.end()) <= 0.0)
      continue;
    std::vector<std::array<double, 2>> cut;
    for (int a = 0; a < 4; ++a) {
      if (d[a] == 0.0) cut.push_back({p[a].x(), p[a].z()});
      for (int c = a + 1; c < 4; ++c)
        if (d[a] * d[c] < 0.0) {
          const Vec3 q = p[a] + d[a] / (d[a] - d[c]) * (p[c] - p[a]);
          cut.push_back({q.x(), q.z()});
        }
    }
    double cx = 0.0, cz = 0.0;
    for (const auto& q : cut) {
      cx += q[0] / static_cast<double>(cut.size());
      cz += q[1] / static_cast<double>(cut.size());
    }
    std::sort(cut.begin(), cut.end(), [&](const auto& u, const auto& v) {
      return std::atan2(u[1] - cz, u[0] - cx) < std::atan2(v[1] - cz, v[0] - cx);
    });
    if (cut.size() >= 3) polygons.push_back(std::move(cut));
  }
  return polygons;
}

// The problem's parameters as (name, value as typed), in the order of their specs.
std::vector<std::pair<std::string, std::string>> parameter_texts(const Parameters& p) {
  std::vector<std::pair<std::string, std::string>> out;
  for (const ParameterSpec& spec : p.specs()) out.emplace_back(spec.name, p.text(spec.name));
  return out;
}

CutForce cut_force(const ContactForce& c) {
  return {c.resolved,
          c.depth,
          {c.direction.x(), c.direction.y(), c.direction.z()},
          {c.force.x(), c.force.y(), c.force.z()}};
}

}  // namespace

CollideCut collide_cut(bool quick, const std::vector<std::string>& sets, const std::string& run) {
  const Prepared ran = prepare("slab", run, quick, sets);
  // The other response's problem; the run's own serves its response.
  const auto other = build(setup("slab", run == "naive" ? "consistent" : "naive", quick, sets));
  const SoftBodies& s = *ran.problem;
  const SoftBodies& naive = run == "naive" ? s : *other;
  const SoftBodies& consistent = run == "naive" ? *other : s;
  const SceneFacts& f = s.facts();
  const Midsurface mid(s);
  const Index dofs = s.dofs();
  const auto& sphere = s.contact().bodies()[0];
  CollideCut cut;
  cut.parameters = parameter_texts(s.parameters());
  cut.run = run;
  cut.dt = ran.dt();
  cut.t_end = ran.setup.t_end;
  cut.k_contact = f.k_contact;
  cut.midplane_z = f.midplane_z;
  cut.thickness = f.thickness;
  cut.depth_below_top = -HUGE_VAL;
  Vec deepest;
  const auto look = [&](long k, const Vec& y) {
    const auto below = depth_below_top(s, mid, y);
    if (below && *below > cut.depth_below_top) {
      cut.depth_below_top = *below;
      cut.step = k;
      deepest = y;
    }
  };
  ran.run([&](long k, double, const Vec& y) { look(k, y); });  // k = 0: the initial state
  if (deepest.size() == 0) {                                   // no contact at all: the start
    deepest = s.initial_state();
    cut.depth_below_top = 0.0;
  }
  cut.t = static_cast<double>(cut.step) * cut.dt;
  const Vec x = deepest.head(dofs);

  double y_mean = 0.0;
  const std::size_t nv = sphere.mesh->vertex_count();
  for (std::size_t v = 0; v < nv; ++v)
    y_mean += x[3 * (sphere.first + static_cast<Index>(v)) + 1] / static_cast<double>(nv);
  cut.plane_y = y_mean;
  cut.half_width = 0.5 * s.parameters().real("spacing");
  for (std::uint32_t b = 0; b < 2; ++b) cut.polygons.push_back(tet_cut(s.contact(), b, x, y_mean));
  cut.midsurface = mid.row(deepest, y_mean);

  std::map<std::pair<std::uint32_t, std::uint32_t>, CutPoint> points;
  const auto collect = [&](const SoftBodies& problem, std::optional<CutForce> CutPoint::*field) {
    // Both responses on this state alone, as a trajectory starting there (no live contacts of
    // the run: the consistent depths are the method's own, as a problem built on it has).
    problem.contact().reset_history();
    for (const ContactForce& c : problem.contact().contacts_at(x).contacts()) {
      const Vec3 p = x.segment<3>(3 * problem.contact().particle(c.body_p, c.vertex));
      if (std::abs(p.y() - cut.plane_y) > cut.half_width) continue;
      CutPoint& point = points[{c.body_p, c.vertex}];
      point.body = c.body_p;
      point.vertex = c.vertex;
      point.position = {p.x(), p.y(), p.z()};
      point.*field = cut_force(c);
    }
  };
  collect(naive, &CutPoint::naive);
  collect(consistent, &CutPoint::consistent);
  const auto count = [](const std::optional<CutForce>& c, CollideCut::Signs& signs) {
    if (c && c->force[2] > 0.0) ++signs.up;
    if (c && c->force[2] < 0.0) ++signs.down;
  };
  for (const auto& [key, point] : points) {
    cut.points.push_back(point);
    if (point.body != 0) continue;
    count(point.naive, cut.naive_signs);
    count(point.consistent, cut.consistent_signs);
  }
  cut.positions.assign(x.data(), x.data() + x.size());
  return cut;
}

bool collide_penetrating(const SoftBodies& s, const Vec& y) {
  for (const ContactForce& c : s.contact().contacts_at(y.head(s.dofs())).contacts())
    if (!c.inverted) return true;
  return false;
}

bool collide_separating(const SoftBodies& s, const std::vector<char>& side, const Vec& y) {
  const Index n = s.dofs();
  Vec3 c[2] = {Vec3::Zero(), Vec3::Zero()}, v[2] = {Vec3::Zero(), Vec3::Zero()};
  double m[2] = {0.0, 0.0};
  for (Index p = 0; p < s.particles(); ++p) {
    const int k = side[static_cast<std::size_t>(p)] ? 1 : 0;
    const double mp = s.masses()[p];
    m[k] += mp;
    c[k] += mp * y.segment<3>(3 * p);
    v[k] += mp * y.segment<3>(n + 3 * p);
  }
  if (!(m[0] > 0.0 && m[1] > 0.0)) return true;
  return (v[0] / m[0] - v[1] / m[1]).dot(c[0] / m[0] - c[1] / m[1]) > 0.0;
}

long collide_tunnelled_points(const SoftBodies& slab_scene, const Vec& y) {
  return tunnelled_points(slab_scene, Midsurface(slab_scene), y);
}

std::optional<double> collide_depth_below_top(const SoftBodies& slab_scene, const Vec& y) {
  return depth_below_top(slab_scene, Midsurface(slab_scene), y);
}

std::vector<std::string> collide_scenes() {
  return {"pair", "slab", "press", "self"};
}

void check_collide_scene(const std::string& scene, bool quick,
                         const std::vector<std::string>& sets) {
  build(setup(scene, "consistent", quick, sets));
}

CollideRow collide_run(const std::string& scene, const std::string& method, bool quick,
                       const std::vector<std::string>& sets) {
  const Prepared prepared = prepare(scene, method, quick, sets);
  const Setup& setup_ = prepared.setup;
  const auto& s = prepared.problem;
  CollideRow row;
  row.scene = scene;
  row.method = method;
  row.status = "ok";
  row.t_end = setup_.t_end;
  row.k_contact = s->facts().k_contact;
  row.parameters = parameter_texts(s->parameters());
  row.dt = prepared.dt();
  if (scene == "press") row.depth_error = depth_error(*s);

  const bool slab = scene == "slab";
  std::optional<Midsurface> mid;
  if (slab) mid.emplace(*s);
  const auto& sphere = s->contact().bodies()[0];
  const std::size_t nv = sphere.mesh->vertex_count();
  // The sign of r_z of each sphere vertex's contact with the slab, in the previous step and
  // this one (0: not in contact).
  std::vector<int> last_sign(nv, 0), sign(nv, 0);
  long flips = 0;
  double deepest = 0.0;  // below the slab's deformed top, over the run
  Vec f_prev;
  double jump = 0.0, f_max = 0.0;
  const RunResult r = prepared.run([&](long, double, const Vec& y) {
    const Vec f = contact_force(*s, y);
    f_max = std::max(f_max, f.norm());
    if (f_prev.size() > 0) jump = std::max(jump, (f - f_prev).norm());
    f_prev = f;
    if (!slab) return;
    deepest = std::max(deepest, depth_below_top(*s, *mid, y).value_or(0.0));
    std::fill(sign.begin(), sign.end(), 0);
    for (const ContactForce& c : s->contact().contacts_at(y.head(s->dofs())).contacts())
      if (c.body_p == 0 && c.body_q == 1 && c.resolved && c.direction.z() != 0.0)
        sign[c.vertex] = c.direction.z() > 0.0 ? 1 : -1;
    for (std::size_t v = 0; v < nv; ++v) {
      if (sign[v] != 0 && last_sign[v] != 0 && sign[v] != last_sign[v]) ++flips;
      last_sign[v] = sign[v];
    }
  });
  if (r.status != RunStatus::ok) row.status = "velocity-verlet: " + r.message;
  row.force_jump = f_max > 0.0 ? jump / f_max : 0.0;
  if (slab) {
    row.direction_flips = flips;
    row.tunnelled_points = tunnelled_points(*s, *mid, r.y_final);
    row.deepest_over_half_thickness = deepest / (0.5 * s->facts().thickness);
  }
  return row;
}

int collide_energy_steps(bool quick) {
  return quick ? 2 : 3;
}

EnergyGain collide_energy_gain(const std::string& scene, const std::string& method, bool quick,
                               const std::vector<std::string>& sets, int k) {
  const Prepared prepared = prepare(scene, method, quick, sets);
  const double h = prepared.dt() / std::pow(2.0, k);
  return energy_gain(*prepared.problem, h, prepared.setup.t_end);
}

CvodeCount collide_cvode(const std::string& scene, const std::string& method, bool quick,
                         const std::vector<std::string>& sets) {
  const Prepared prepared = prepare(scene, method, quick, sets);
  CvodeCount c;
  c.error_test_failures = cvode_failures(*prepared.problem, prepared.setup.t_end, c.status);
  return c;
}

void complete_row(CollideRow& row, std::vector<EnergyGain> gains, const CvodeCount& cvode) {
  row.energy_gain = std::move(gains);
  row.cvode_error_test_failures = cvode.error_test_failures;
  if (!cvode.status.empty() && row.status == "ok") row.status = cvode.status;
}

CollideRow collide_row(const std::string& scene, const std::string& method, bool quick,
                       const std::vector<std::string>& sets) {
  CollideRow row = collide_run(scene, method, quick, sets);
  std::vector<EnergyGain> gains;
  for (int k = 0; k < collide_energy_steps(quick); ++k)
    gains.push_back(collide_energy_gain(scene, method, quick, sets, k));
  complete_row(row, std::move(gains), collide_cvode(scene, method, quick, sets));
  return row;
}

}  // namespace odestudy
