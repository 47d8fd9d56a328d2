#include "odestudy/collision/spatial_hash.hpp"

#include <algorithm>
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

void BoxPairHash::seal(double max_extent) {
  const auto extent = [](const Aabb& b) { return (b.hi - b.lo).maxCoeff(); };
  double largest = 0.0;
  for (const Item& item : items_) {
    const double e = extent(item.box);
    if (e <= max_extent) largest = std::max(largest, e);
  }
  // L' >= every hashed box's extent, with the margin for the rounding of lo - L' (header);
  // at least 2^-500 so that 1 / L' stays finite (any larger cell is as correct).
  const double reach = std::max(largest > 0.0 ? largest * (1.0 + 0x1p-20) : max_extent, 0x1p-500);
  const double far = 0x1p29 * reach;
  hash_.clear();
  hash_.set_cell_size(reach);
  oversized_.clear();
  oversized_flag_.assign(items_.size(), 0);
  corner_.resize(items_.size());
  for (std::uint32_t k = 0; k < items_.size(); ++k) {
    const Aabb& box = items_[k].box;
    // Not "e > max_extent" and "|x| >= far": NaN lands here too.
    if (!(extent(box) <= max_extent) || !(box.lo.cwiseAbs().maxCoeff() < far) ||
        !(box.hi.cwiseAbs().maxCoeff() < far)) {
      oversized_.push_back(k);
      oversized_flag_[k] = 1;
      continue;
    }
    corner_[k] = hash_.cell_of(box.lo);
    hash_.insert(corner_[k], k);
  }
  hash_.seal();
  SortedBoxes& s = sorted_;
  s.cell.clear();
  s.item.clear();
  for (int a = 0; a < 3; ++a) {
    s.lo[a].clear();
    s.hi[a].clear();
  }
  hash_.for_each_entry([&](const Cell& c, std::uint32_t k, NoPayload) {
    s.cell.push_back(c);
    s.item.push_back(k);
    for (int a = 0; a < 3; ++a) {
      s.lo[a].push_back(items_[k].box.lo[a]);
      s.hi[a].push_back(items_[k].box.hi[a]);
    }
  });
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
