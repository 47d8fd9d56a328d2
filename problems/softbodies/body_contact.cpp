#include "odestudy/problems/softbodies/body_contact.hpp"

#include <algorithm>
#include <stdexcept>

namespace odestudy {

BodyContact::BodyContact(std::vector<Body> bodies, DetectionSettings detection,
                         ResponseSettings response)
    : bodies_(std::move(bodies)), detector_(detection), response_(response) {
  for (const Body& b : bodies_) {
    if (b.mesh == nullptr) throw std::invalid_argument("BodyContact: a body without a mesh");
    states_.push_back({b.mesh.get(), {}, b.self_collision});
  }
  forces_.resize(bodies_.size());
}

void BodyContact::reset_history() const {
  response_.reset_history();
  committed_ = false;
  valid_ = false;  // the cached evaluation read the old history
}

void BodyContact::update(CRef x, bool count, double t) const {
  if (count && committed_ && t < t_committed_) reset_history();
  const auto commit = [&] {
    response_.commit();
    committed_ = true;
    t_committed_ = t;
  };
  if (valid_ && x.size() == x_.size() && x == x_) {
    // Detected for an observation first: counted and committed when the integrator uses it.
    if (count && !counted_) accumulate();
    if (count) commit();
    return;
  }
  x_ = x;
  for (std::size_t b = 0; b < bodies_.size(); ++b) {
    const auto n = 3 * bodies_[b].mesh->vertex_count();
    states_[b].x = std::span<const double>(x_.data() + 3 * bodies_[b].first, n);
  }
  detector_.detect(states_);
  response_.compute(states_, detector_);
  valid_ = true;
  counted_ = false;
  if (count) {
    accumulate();
    commit();
  }
}

void BodyContact::accumulate() const {
  counted_ = true;
  const DetectionCounters& d = detector_.counters();
  const ResponseCounters& r = response_.counters();
  totals_.evaluations += 1;
  totals_.candidates += static_cast<double>(d.vertex_candidates);
  totals_.tests += static_cast<double>(d.vertex_tests);
  totals_.penetrating += static_cast<double>(r.penetrating_points);
  totals_.border += static_cast<double>(r.border_points);
  totals_.propagated += static_cast<double>(r.propagated_points);
  totals_.unreached += static_cast<double>(r.unreached_points);
  totals_.detection_seconds += d.seconds;
  totals_.response_seconds += r.seconds;
  totals_.inverted_tet_points += static_cast<double>(r.inverted_tet_points);
}

const PenaltyResponse& BodyContact::contacts_at(CRef x) const {
  update(x, false);
  return response_;
}

void BodyContact::add_force(double t, CRef x, CRef /*v*/, VRef f) const {
  update(x, true, t);
  for (std::size_t b = 0; b < bodies_.size(); ++b)
    forces_[b] =
        std::span<double>(f.data() + 3 * bodies_[b].first, 3 * bodies_[b].mesh->vertex_count());
  response_.add_forces(forces_);
}

void BodyContact::add_jacobian_blocks(double t, CRef x, CRef /*v*/, Stiffness /*kind*/,
                                      ParticleBlocks& blocks) const {
  update(x, true, t);
  const Mat3 zero = Mat3::Zero();
  for (const ContactForce& c : response_.contacts()) {
    const ContactLinearization l = response_.linearization(c);
    if (!c.resolved || c.depth <= 0.0) continue;
    for (int a = 0; a < 5; ++a) blocks.add(particle(l.body[a], l.vertex[a]), l.block(a, a), zero);
  }
}

void BodyContact::add_stiffness_product(double t, CRef x, CRef /*v*/, Stiffness /*kind*/, CRef p,
                                        VRef out) const {
  update(x, true, t);
  for (const ContactForce& c : response_.contacts()) {
    if (!c.resolved || c.depth <= 0.0) continue;
    const ContactLinearization l = response_.linearization(c);
    // sum_b df_a/dx_b p_b = -g_a k A u,  u = sum_b g_b p_b
    Vec3 u = Vec3::Zero();
    for (int b = 0; b < 5; ++b) u += l.g[b] * p.segment<3>(3 * particle(l.body[b], l.vertex[b]));
    const Vec3 ku = l.k_projector * u;
    for (int a = 0; a < 5; ++a) out.segment<3>(3 * particle(l.body[a], l.vertex[a])) -= l.g[a] * ku;
  }
}

double BodyContact::potential(CRef x) const {
  update(x, false);
  const double k = response_.settings().k_contact;
  double e = 0.0;
  for (const ContactForce& c : response_.contacts())
    if (c.resolved && c.depth > 0.0) e += 0.5 * k * c.depth * c.depth;
  return e;
}

std::vector<WorkCounter> BodyContact::work_counters() const {
  return {{"contact_evaluations", totals_.evaluations},
          {"contact_candidate_pairs", totals_.candidates},
          {"contact_tests", totals_.tests},
          {"contact_penetrating_points", totals_.penetrating},
          {"contact_border_points", totals_.border},
          {"contact_propagated_points", totals_.propagated},
          {"contact_unreached_points", totals_.unreached},
          {"contact_detection_seconds", totals_.detection_seconds},
          {"contact_response_seconds", totals_.response_seconds},
          {"contact_inverted_tet_points", totals_.inverted_tet_points}};
}

}  // namespace odestudy
