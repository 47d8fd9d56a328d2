#include "odestudy/collision/spatial_hash.hpp"

#include <stdexcept>

namespace odestudy {

void BoxHash::clear() {
  hash_.clear();
  items_.clear();
  oversized_.clear();
}

void BoxHash::insert(std::uint32_t id, const Aabb& box) {
  const CellRange range = hash_.cells_of(box);
  const auto k = static_cast<std::uint32_t>(items_.size());
  items_.push_back({id, box, range});
  if (range.count() > kMaxCells) {
    oversized_.push_back(k);
    return;
  }
  range.for_each([&](const Cell& c) { hash_.insert(c, k); });
}

std::size_t next_prime(std::size_t n) {
  if (n <= 2) return 2;
  for (std::size_t c = n | 1;; c += 2) {
    bool prime = true;
    for (std::size_t d = 3; d * d <= c; d += 2) {
      if (c % d == 0) {
        prime = false;
        break;
      }
    }
    if (prime) return c;
  }
}

}  // namespace odestudy
