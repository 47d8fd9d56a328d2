#include "odestudy/collision/spatial_hash.hpp"

#include <stdexcept>

namespace odestudy {

void SpatialHash::configure(double cell_size, std::size_t table_size) {
  if (!(cell_size > 0.0) || !std::isfinite(cell_size)) {
    throw std::invalid_argument("SpatialHash: the cell size must be finite and > 0");
  }
  if (table_size < 1 || table_size > std::size_t{1} << 31) {
    throw std::invalid_argument("SpatialHash: the table size must be in [1, 2^31]");
  }
  cell_size_ = cell_size;
  inverse_cell_size_ = 1.0 / cell_size;
  buckets_.assign(table_size, Bucket{});
  entries_.clear();
  now_ = 1;
}

void SpatialHash::clear() {
  entries_.clear();
  if (++now_ == 0) {
    // After 2^32 - 1 clears the stamps wrap: sweep once, so no old bucket looks current.
    for (Bucket& b : buckets_) b = Bucket{};
    now_ = 1;
  }
}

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
