// The spatial hash of M. Teschner, B. Heidelberger, M. Müller, D. Pomeranets, M. Gross,
// "Optimized Spatial Hashing for Collision Detection of Deformable Objects", VMV 2003:
//
//   cell(p) = (floor(p_x / l), floor(p_y / l), floor(p_z / l))       integer cell coordinates
//   hash(i, j, k) = (i 73856093 xor j 19349663 xor k 83492791) mod T
//
// with l the cell size (about the mean edge length) and T the table size (a prime, about the
// number of entries). floor, not truncation toward zero, so that cells -1 and 0 are distinct;
// the products are taken in unsigned 32-bit arithmetic (wrapping, as the paper's 32-bit
// integers), so the xor is never negative and neither is its remainder. Cell coordinates are
// clamped to +-2^30 (far beyond any scene; a non-finite coordinate lands on the lower clamp),
// so a diverging simulation cannot overflow them.
//
// Each bucket carries a time stamp: clear() only advances the current stamp, and a bucket
// whose stamp is older is empty. Clearing is O(1) and the table is never swept. Entries of a
// bucket form a singly linked list and record their true cell: a query of cell c returns only
// entries of c, never those of other cells hashed to the same bucket (hash collisions cost
// time, not correctness; even T = 1 gives exact answers).
//
// BoxHash stores boxes (a tet's or a triangle's bounding box) in every cell they cover and
// answers "which stored boxes overlap this box", each once: a pair of boxes is reported only
// from the cell max(lo_a, lo_b) (componentwise), the first cell the two cell ranges share.
// Boxes covering more than kMaxCells cells go to a short list that every query checks
// directly, and a query covering more cells than there are stored boxes checks every box:
// neither a stretched tet nor a tiny cell size can make the cost unbounded.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace odestudy {

struct Cell {
  std::int32_t x = 0, y = 0, z = 0;
  bool operator==(const Cell&) const = default;
};

// The componentwise maximum (the first cell two ranges share).
inline Cell max_cell(const Cell& a, const Cell& b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}

// The closed range lo <= cell <= hi (componentwise).
struct CellRange {
  Cell lo, hi;
  // The number of cells, in double (it can exceed any integer type for huge boxes).
  double count() const {
    const auto extent = [](std::int32_t a, std::int32_t b) {
      return static_cast<double>(b) - static_cast<double>(a) + 1.0;
    };
    return extent(lo.x, hi.x) * extent(lo.y, hi.y) * extent(lo.z, hi.z);
  }
  bool contains(const Cell& c) const {
    return lo.x <= c.x && c.x <= hi.x && lo.y <= c.y && c.y <= hi.y && lo.z <= c.z && c.z <= hi.z;
  }
  template <class F>
  void for_each(F&& f) const {
    for (std::int32_t z = lo.z; z <= hi.z; ++z)
      for (std::int32_t y = lo.y; y <= hi.y; ++y)
        for (std::int32_t x = lo.x; x <= hi.x; ++x) f(Cell{x, y, z});
  }
};

// A closed axis-aligned box.
struct Aabb {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(HUGE_VAL);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-HUGE_VAL);

  void extend(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  bool contains(const Eigen::Vector3d& p) const {
    return lo.x() <= p.x() && p.x() <= hi.x() && lo.y() <= p.y() && p.y() <= hi.y() &&
           lo.z() <= p.z() && p.z() <= hi.z();
  }
  bool overlaps(const Aabb& b) const {
    return lo.x() <= b.hi.x() && b.lo.x() <= hi.x() && lo.y() <= b.hi.y() && b.lo.y() <= hi.y() &&
           lo.z() <= b.hi.z() && b.lo.z() <= hi.z();
  }
};

class SpatialHash {
 public:
  // Sizes the table (setup: allocates). cell_size > 0, table_size >= 1.
  void configure(double cell_size, std::size_t table_size);
  double cell_size() const { return cell_size_; }
  std::size_t table_size() const { return buckets_.size(); }

  Cell cell_of(const Eigen::Vector3d& p) const {
    return {coordinate(p.x()), coordinate(p.y()), coordinate(p.z())};
  }
  CellRange cells_of(const Aabb& box) const { return {cell_of(box.lo), cell_of(box.hi)}; }

  // (x 73856093 xor y 19349663 xor z 83492791) mod T, in unsigned 32-bit arithmetic.
  std::size_t bucket_of(const Cell& c) const {
    const std::uint32_t h = (static_cast<std::uint32_t>(c.x) * 73856093u) ^
                            (static_cast<std::uint32_t>(c.y) * 19349663u) ^
                            (static_cast<std::uint32_t>(c.z) * 83492791u);
    return h % static_cast<std::uint32_t>(buckets_.size());
  }

  // Empties the table in O(1) (a new time stamp); the entries' storage is kept.
  void clear();
  void insert(const Cell& c, std::uint32_t id) {
    Bucket& b = buckets_[bucket_of(c)];
    if (b.stamp != now_) {
      b.stamp = now_;
      b.head = -1;
    }
    entries_.push_back({c, id, b.head});
    b.head = static_cast<std::int32_t>(entries_.size() - 1);
  }
  std::size_t size() const { return entries_.size(); }

  // f(id) for every entry inserted with cell c since the last clear().
  template <class F>
  void for_each_in_cell(const Cell& c, F&& f) const {
    const Bucket& b = buckets_[bucket_of(c)];
    if (b.stamp != now_) return;
    for (std::int32_t e = b.head; e >= 0; e = entries_[e].next) {
      if (entries_[e].cell == c) f(entries_[e].id);
    }
  }
  // f(cell, id) for every entry, in insertion order.
  template <class F>
  void for_each_entry(F&& f) const {
    for (const Entry& e : entries_) f(e.cell, e.id);
  }

 private:
  // floor(v / l) clamped to +-2^30 (NaN to the lower clamp): truncation, corrected by one
  // below zero, is floor for every value in the clamped range.
  std::int32_t coordinate(double v) const {
    constexpr double kLimit = 1073741824.0;  // 2^30
    double s = v * inverse_cell_size_;
    if (!(s >= -kLimit)) s = -kLimit;
    if (s > kLimit) s = kLimit;
    const auto i = static_cast<std::int32_t>(s);
    return i - (s < static_cast<double>(i));
  }

  struct Bucket {
    std::uint32_t stamp = 0;
    std::int32_t head = -1;
  };
  struct Entry {
    Cell cell;
    std::uint32_t id;
    std::int32_t next;
  };
  double cell_size_ = 1.0, inverse_cell_size_ = 1.0;
  std::vector<Bucket> buckets_;
  std::vector<Entry> entries_;
  std::uint32_t now_ = 1;
};

class BoxHash {
 public:
  static constexpr double kMaxCells = 64.0;

  void configure(double cell_size, std::size_t table_size) {
    hash_.configure(cell_size, table_size);
  }
  const SpatialHash& hash() const { return hash_; }
  void clear();
  void insert(std::uint32_t id, const Aabb& box);
  std::size_t size() const { return items_.size(); }

  // f(id) once for every stored box that overlaps `box` (closed boxes).
  template <class F>
  void query(const Aabb& box, F&& f) const {
    const CellRange range = hash_.cells_of(box);
    if (range.count() > std::max(kMaxCells, static_cast<double>(items_.size()))) {
      for (const Item& item : items_) {
        if (item.box.overlaps(box)) f(item.id);
      }
      return;
    }
    range.for_each([&](const Cell& c) {
      hash_.for_each_in_cell(c, [&](std::uint32_t k) {
        const Item& item = items_[k];
        if (max_cell(item.cells.lo, range.lo) == c && item.box.overlaps(box)) f(item.id);
      });
    });
    for (std::uint32_t k : oversized_) {
      if (items_[k].box.overlaps(box)) f(items_[k].id);
    }
  }

  // For searches by cells (the closest-point rings): f(item) for every box stored in cell c,
  // then the oversized ones through for_each_oversized.
  struct Item {
    std::uint32_t id;
    Aabb box;
    CellRange cells;
  };
  template <class F>
  void for_each_in_cell(const Cell& c, F&& f) const {
    hash_.for_each_in_cell(c, [&](std::uint32_t k) { f(items_[k]); });
  }
  template <class F>
  void for_each_oversized(F&& f) const {
    for (std::uint32_t k : oversized_) f(items_[k]);
  }
  const std::vector<Item>& items() const { return items_; }

 private:
  SpatialHash hash_;
  std::vector<Item> items_;
  std::vector<std::uint32_t> oversized_;
};

// The smallest prime >= n (n >= 2 gives n or more; 0 and 1 give 2).
std::size_t next_prime(std::size_t n);

}  // namespace odestudy
