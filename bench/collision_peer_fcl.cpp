// FCL peer for bench_collision (collision_peers.hpp): its broad-phase managers on one box
// object per tet and per vertex.
#include <fcl/broadphase/broadphase_dynamic_AABB_tree.h>
#include <fcl/broadphase/broadphase_spatialhash.h>
#include <fcl/geometry/shape/box.h>

#include "bench/collision_peers.hpp"
#include "odestudy/collision/detection.hpp"

namespace odestudy::bench {

namespace {

using Manager = fcl::BroadPhaseCollisionManager<double>;
using Object = fcl::CollisionObject<double>;

// The tet's bounding box, or the vertex as a box of size zero, padded by a few ulps: FCL
// rebuilds the box from its centre and sides, which rounds, and a tet's own vertices lie on
// its box. The callback then applies our closed box test, so the count is exact.
void place(Object& object, fcl::Box<double>& box, const Vec3& lo, const Vec3& hi) {
  const Vec3 pad = 1e-13 * (Vec3::Ones() + lo.cwiseAbs().cwiseMax(hi.cwiseAbs()));
  box.side = hi - lo + 2.0 * pad;
  box.computeLocalAABB();
  object.setTranslation(0.5 * (lo + hi));
  object.computeAABB();
}

struct Count {
  const BodyState* body;
  std::size_t pairs = 0;
};

// An object's user data: its index times 2, plus 1 for a tet.
void* tag(std::size_t index, bool tet) {
  return reinterpret_cast<void*>(static_cast<std::uintptr_t>(2 * index + (tet ? 1 : 0)));
}

// Called for every (tet, vertex) pair, in either order, whose boxes FCL found overlapping
// (the tree) or in a shared cell (the hash): our box test, as our broad phase applies it.
bool count_pair(Object* a, Object* b, void* data) {
  auto& count = *static_cast<Count*>(data);
  auto ta = reinterpret_cast<std::uintptr_t>(a->getUserData());
  auto tb = reinterpret_cast<std::uintptr_t>(b->getUserData());
  if ((ta & 1) == 0) std::swap(ta, tb);
  const auto t = static_cast<std::uint32_t>(ta >> 1), v = static_cast<std::uint32_t>(tb >> 1);
  count.pairs += box_of(tet_positions(*count.body, t)).contains(vertex_position(count.body->x, v));
  return false;
}

}  // namespace

struct FclBroadPhase::Impl {
  std::vector<std::shared_ptr<fcl::Box<double>>> boxes;
  std::vector<std::unique_ptr<Object>> objects;  // tets first, then vertices
  std::unique_ptr<Manager> tets, vertices;       // one manager each, collided with each other
};

FclBroadPhase::FclBroadPhase(Kind kind, const BodyState& body, double cell_size)
    : impl_(std::make_unique<Impl>()) {
  Aabb scene;
  for (std::uint32_t v = 0; v < body.body->vertex_count(); ++v)
    scene.extend(vertex_position(body.x, v));
  const std::size_t tets = body.body->tets().size(), count = tets + body.body->vertex_count();
  const auto make_manager = [&](std::size_t objects) -> std::unique_ptr<Manager> {
    if (kind == Kind::dynamic_aabb_tree) {
      return std::make_unique<fcl::DynamicAABBTreeCollisionManager<double>>();
    }
    const Vec3 margin = Vec3::Constant(cell_size);
    return std::make_unique<fcl::SpatialHashingCollisionManager<double>>(
        cell_size, scene.lo - margin, scene.hi + margin, static_cast<unsigned>(2 * objects));
  };
  impl_->tets = make_manager(tets);
  impl_->vertices = make_manager(count - tets);
  std::vector<Object*> tet_objects, vertex_objects;
  for (std::size_t k = 0; k < count; ++k) {
    auto box = std::make_shared<fcl::Box<double>>(0.0, 0.0, 0.0);
    auto object = std::make_unique<Object>(box);
    object->setUserData(tag(k < tets ? k : k - tets, k < tets));
    (k < tets ? tet_objects : vertex_objects).push_back(object.get());
    impl_->boxes.push_back(box);
    impl_->objects.push_back(std::move(object));
  }
  place_all(body);
  impl_->tets->registerObjects(tet_objects);
  impl_->vertices->registerObjects(vertex_objects);
  impl_->tets->setup();
  impl_->vertices->setup();
}

FclBroadPhase::~FclBroadPhase() = default;

void FclBroadPhase::place_all(const BodyState& body) {
  const std::size_t tets = body.body->tets().size();
  for (std::uint32_t t = 0; t < tets; ++t) {
    const Aabb box = box_of(tet_positions(body, t));
    place(*impl_->objects[t], *impl_->boxes[t], box.lo, box.hi);
  }
  for (std::uint32_t v = 0; v < body.body->vertex_count(); ++v) {
    const Vec3 p = vertex_position(body.x, v);
    place(*impl_->objects[tets + v], *impl_->boxes[tets + v], p, p);
  }
}

std::size_t FclBroadPhase::candidates(const BodyState& body) {
  place_all(body);
  impl_->tets->update();
  impl_->vertices->update();
  Count count{&body};
  impl_->tets->collide(impl_->vertices.get(), &count, count_pair);
  return count.pairs;
}

}  // namespace odestudy::bench
