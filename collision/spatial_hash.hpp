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
// whose stamp is older is empty. Clearing is O(1) and the table is never swept. After the
// inserts, seal() sorts the entries by bucket (radix sort, O(entries)) so that each bucket's
// entries are one contiguous run, and stamps the buckets it fills with their run. Entries
// record their true cell: a query of cell c returns only entries of c, never those of other
// cells hashed to the same bucket (hash collisions cost time, not correctness; even T = 1
// gives exact answers).
//
// Dense layout: when the cells of the entries span a box of at most T cells (a compact body,
// or the contact region of a few), seal() uses as a cell's bucket its index in that box in
// (z, y, x) order instead of the hash: a collision-free hash into the same table (the dense
// counting-sort grid, with the same stamps and the same radix sort). The entries then lie in
// memory in spatial order, and a query sweeping neighbouring cells (the tets in mesh order)
// walks them as a few streams; with the hash every new cell is a jump to a random bucket and
// a random run, which at 10k tets and more no longer hit the nearest caches. A cell outside
// the box has no entries. Both layouts give the same entries of a cell in the same (insertion)
// order, so every result is the same; configure(..., false) keeps the hash always.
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
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace odestudy {

struct Cell {
  std::int32_t x = 0, y = 0, z = 0;
  bool operator==(const Cell&) const = default;
};

// The componentwise maximum (the first cell two ranges share) and minimum.
inline Cell max_cell(const Cell& a, const Cell& b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
inline Cell min_cell(const Cell& a, const Cell& b) {
  return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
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
  // Both tests combine their comparisons with & rather than &&: one branch on the answer,
  // not one on each comparison (in the broad phases' loops, where the answers are mixed,
  // each branch is a likely misprediction). The same answer, NaN included.
  bool contains(const Eigen::Vector3d& p) const {
    return (lo.x() <= p.x()) & (p.x() <= hi.x()) & (lo.y() <= p.y()) & (p.y() <= hi.y()) &
           (lo.z() <= p.z()) & (p.z() <= hi.z());
  }
  bool overlaps(const Aabb& b) const {
    return (lo.x() <= b.hi.x()) & (b.lo.x() <= hi.x()) & (lo.y() <= b.hi.y()) &
           (b.lo.y() <= hi.y()) & (lo.z() <= b.hi.z()) & (b.lo.z() <= hi.z());
  }
};

// What an entry carries besides its id: nothing, or (for points) a copy of the position and
// the body, so that a query reads them from the entry it has just loaded.
struct NoPayload {};
struct PointPayload {
  double x = 0.0, y = 0.0, z = 0.0;
  std::uint32_t body = 0;
};

// Entries are inserted, then seal() sorts them by bucket (a radix sort, O(entries), no pass
// over the table) and stamps the buckets it fills with where their run starts and how long it
// is: a bucket's entries are contiguous in memory, and a query walks them in one sweep.
template <class Payload>
class BasicSpatialHash {
 public:
  // Sizes the table (setup: allocates). cell_size > 0 and finite, 1 <= table_size <= 2^31;
  // allow_dense: the dense layout when the entries' cells fit in the table (header).
  void configure(double cell_size, std::size_t table_size, bool allow_dense = true) {
    if (!(cell_size > 0.0) || !std::isfinite(cell_size)) {
      throw std::invalid_argument("SpatialHash: the cell size must be finite and > 0");
    }
    if (table_size < 1 || table_size > std::size_t{1} << 31) {
      throw std::invalid_argument("SpatialHash: the table size must be in [1, 2^31]");
    }
    cell_size_ = cell_size;
    inverse_cell_size_ = 1.0 / cell_size;
    buckets_.assign(table_size, Bucket{});
    magic_ = ~std::uint64_t{0} / table_size + 1;  // wraps to 0 for T = 1, where h mod 1 = 0
    entries_.clear();
    now_ = 1;
    allow_dense_ = allow_dense;
    dense_ = false;
  }
  double cell_size() const { return cell_size_; }
  std::size_t table_size() const { return buckets_.size(); }
  // Whether the last seal() chose the dense layout.
  bool dense() const { return dense_; }
  // A new cell size for the next inserts (no allocation); only on an empty table.
  void set_cell_size(double cell_size) {
    assert(entries_.empty() && cell_size > 0.0 && std::isfinite(cell_size));
    cell_size_ = cell_size;
    inverse_cell_size_ = 1.0 / cell_size;
  }

  Cell cell_of(const Eigen::Vector3d& p) const {
    return {coordinate(p.x()), coordinate(p.y()), coordinate(p.z())};
  }
  CellRange cells_of(const Aabb& box) const { return {cell_of(box.lo), cell_of(box.hi)}; }

  // (x 73856093 xor y 19349663 xor z 83492791) mod T, in unsigned 32-bit arithmetic.
  std::uint32_t bucket_of(const Cell& c) const {
    const std::uint32_t h = (static_cast<std::uint32_t>(c.x) * 73856093u) ^
                            (static_cast<std::uint32_t>(c.y) * 19349663u) ^
                            (static_cast<std::uint32_t>(c.z) * 83492791u);
    // h mod T without a division (D. Lemire, O. Kaser, N. Kurz, "Faster remainder by direct
    // computation", 2019): exact for 32-bit h and T; magic_ = floor((2^64 - 1) / T) + 1.
    __extension__ using Uint128 = unsigned __int128;
    const std::uint64_t fraction = magic_ * h;
    return static_cast<std::uint32_t>((static_cast<Uint128>(fraction) * buckets_.size()) >> 64);
  }

  // Empties the table in O(1) (a new time stamp); the entries' storage is kept.
  void clear() {
    entries_.clear();
    sealed_ = false;
    if (++now_ == 0) {
      // After 2^32 - 1 clears the stamps wrap: sweep once, so no old bucket looks current.
      for (Bucket& b : buckets_) b = Bucket{};
      now_ = 1;
    }
  }
  void insert(const Cell& c, std::uint32_t id, const Payload& payload = {}) {
    entries_.push_back({c, id, payload});
    sealed_ = false;
  }
  // Sorts the entries by bucket and stamps the buckets; queries need it after inserts.
  void seal();
  std::size_t size() const { return entries_.size(); }

  // f(id, payload) for every entry inserted with cell c since the last clear().
  template <class F>
  void for_each_in_cell(const Cell& c, F&& f) const {
    assert(sealed_);
    const std::uint32_t slot = slot_of(c);
    if (slot == kNoSlot) return;
    const Bucket& b = buckets_[slot];
    if (b.stamp != now_) return;
    for (std::uint32_t e = b.start, end = b.start + b.count; e < end; ++e) {
      if (entries_[e].cell == c) f(entries_[e].id, entries_[e].payload);
    }
  }
  // The entries of cell c's bucket as positions [first, last) in for_each_entry's order (after
  // seal(): sorted by bucket). With the hash the run may hold entries of other cells that
  // share the bucket: the caller compares their cells. Empty when the bucket is.
  std::array<std::uint32_t, 2> bucket_run(const Cell& c) const {
    assert(sealed_);
    const std::uint32_t slot = slot_of(c);
    if (slot == kNoSlot || buckets_[slot].stamp != now_) return {0, 0};
    return {buckets_[slot].start, buckets_[slot].start + buckets_[slot].count};
  }
  // f(cell, id, payload) for every entry (after seal(), in bucket order).
  template <class F>
  void for_each_entry(F&& f) const {
    for (const Entry& e : entries_) f(e.cell, e.id, e.payload);
  }

 private:
  static constexpr std::uint32_t kNoSlot = ~std::uint32_t{0};
  // The bucket of cell c in the layout of the last seal(): its index in the dense box (kNoSlot
  // outside it), or the hash.
  std::uint32_t slot_of(const Cell& c) const {
    if (!dense_) return bucket_of(c);
    if (!dense_box_.contains(c)) return kNoSlot;
    const CellRange& r = dense_box_;
    return (static_cast<std::uint32_t>(c.z - r.lo.z) * dense_y_ +
            static_cast<std::uint32_t>(c.y - r.lo.y)) *
               dense_x_ +
           static_cast<std::uint32_t>(c.x - r.lo.x);
  }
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
    std::uint32_t start = 0, count = 0;
  };
  struct Entry {
    Cell cell;
    std::uint32_t id;  // no bucket: recomputed where needed, the entry is 8 bytes smaller
    [[no_unique_address]] Payload payload;
  };
  double cell_size_ = 1.0, inverse_cell_size_ = 1.0;
  std::uint64_t magic_ = 0;
  std::vector<Bucket> buckets_;
  std::vector<Entry> entries_, sorted_;
  std::vector<std::uint32_t> counts_;
  std::uint32_t now_ = 1;
  bool sealed_ = true;
  bool allow_dense_ = true, dense_ = false;
  CellRange dense_box_;                      // the entries' cells, in the dense layout
  std::uint32_t dense_x_ = 0, dense_y_ = 0;  // its extents along x and y
  std::size_t dense_count_ = 0;              // its cells
};

template <class Payload>
void BasicSpatialHash<Payload>::seal() {
  // The layout: dense when the box of the entries' cells has at most T cells.
  dense_ = false;
  if (allow_dense_ && !entries_.empty()) {
    CellRange box{entries_.front().cell, entries_.front().cell};
    for (const Entry& e : entries_) {
      box.lo = min_cell(box.lo, e.cell);
      box.hi = max_cell(box.hi, e.cell);
    }
    if (box.count() <= static_cast<double>(buckets_.size())) {
      dense_ = true;
      dense_box_ = box;
      dense_x_ = static_cast<std::uint32_t>(box.hi.x - box.lo.x) + 1;
      dense_y_ = static_cast<std::uint32_t>(box.hi.y - box.lo.y) + 1;
      dense_count_ = static_cast<std::size_t>(box.count());
    }
  }
  // LSD radix sort by bucket, 11 bits a pass, as many passes as the table size needs; stable,
  // so each bucket keeps the insertion order.
  constexpr unsigned kBits = 11, kRadix = 1u << kBits;
  counts_.resize(kRadix);
  sorted_.resize(entries_.size());
  const std::uint64_t top = (dense_ ? dense_count_ : buckets_.size()) - 1;  // largest bucket
  for (unsigned shift = 0; (top >> shift) > 0; shift += kBits) {
    std::fill(counts_.begin(), counts_.end(), 0u);
    for (const Entry& e : entries_) ++counts_[(slot_of(e.cell) >> shift) & (kRadix - 1)];
    std::uint32_t sum = 0;
    for (std::uint32_t& c : counts_) {
      const std::uint32_t n = c;
      c = sum;
      sum += n;
    }
    for (const Entry& e : entries_) {
      sorted_[counts_[(slot_of(e.cell) >> shift) & (kRadix - 1)]++] = e;
    }
    entries_.swap(sorted_);
  }
  for (std::uint32_t i = 0; i < entries_.size();) {
    std::uint32_t j = i + 1;
    const std::uint32_t slot = slot_of(entries_[i].cell);
    while (j < entries_.size() && slot_of(entries_[j].cell) == slot) ++j;
    buckets_[slot] = {now_, i, j - i};
    i = j;
  }
  sealed_ = true;
}

using SpatialHash = BasicSpatialHash<NoPayload>;
using PointHash = BasicSpatialHash<PointPayload>;

class BoxHash {
 public:
  static constexpr double kMaxCells = 64.0;

  void configure(double cell_size, std::size_t table_size, bool allow_dense = true) {
    hash_.configure(cell_size, table_size, allow_dense);
  }
  const SpatialHash& hash() const { return hash_; }
  void clear();
  void insert(std::uint32_t id, const Aabb& box);
  void seal() { hash_.seal(); }  // after the inserts, before the queries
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
      hash_.for_each_in_cell(c, [&](std::uint32_t k, NoPayload) {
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
    hash_.for_each_in_cell(c, [&](std::uint32_t k, NoPayload) { f(items_[k]); });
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

// BoxPairHash finds every pair of overlapping boxes once (the tet-pair pass). Each box is
// stored in the one cell of its lower corner, with a cell size L' >= every stored box's
// extent, chosen at seal() from the boxes: L' = (1 + 2^-20) x the largest extent. Box a then
// meets every box c that overlaps it among the cells from cell(lo_a - L') to cell(hi_a)
// (lo_a - L' <= lo_c <= hi_a; cell() is monotone; the factor covers the rounding of the
// subtraction while |lo_a| < 2^29 L'), two or three cells an axis. Of such a pair only the
// box whose corner cell comes first (in (z, y, x) order, then in insertion order) reports it,
// so a query visits only the cells at or after its own. Against BoxHash (every box in each of
// the 8 to 27 cells it covers, each pair seen from both sides and kept once): each box is
// stored once, a query walks about a third of the entries, and no pair is found twice.
// Boxes wider than `max_extent` (stretched tets) or far out (|coordinate| >= 2^29 L') are not
// hashed: they are checked against every box directly, so they cannot blow up the cell size.
//
// The walk's layout: after the hash's sort, the hashed boxes are copied in bucket order into
// separate arrays (cell, the six bounds, the index), and a query sweeps a bucket's run
// evaluating each entry's cell and overlap tests without a branch, writing the indices of
// the hits into a small buffer (advanced by the test's answer) that it then reports. Of the
// entries a query sweeps about a third overlap (a jittered box mesh); a branch on each answer
// would be mispredicted that often. The same pairs in the same order as one test an entry.
class BoxPairHash {
 public:
  struct Item {
    std::uint32_t id;
    Aabb box;
  };

  void configure(std::size_t table_size, bool allow_dense = true) {
    hash_.configure(1.0, table_size, allow_dense);
  }
  bool dense() const { return hash_.dense(); }
  std::size_t table_size() const { return hash_.table_size(); }
  double cell_size() const { return hash_.cell_size(); }
  void clear() {
    hash_.clear();
    items_.clear();
    oversized_.clear();
  }
  void insert(std::uint32_t id, const Aabb& box) { items_.push_back({id, box}); }
  // Hashes the boxes no wider than max_extent (> 0) on every axis; after the inserts.
  void seal(double max_extent);
  std::size_t size() const { return items_.size(); }
  const std::vector<Item>& items() const { return items_; }

  // f(k, m) once for every pair of stored boxes that overlap (closed boxes), k and m their
  // insertion indices (k != m, in no fixed order); the pairs of one k come one after another.
  template <class F>
  void for_each_overlapping_pair(F&& f) const;

 private:
  // The hashed boxes in bucket order (the hash's runs index these arrays).
  struct SortedBoxes {
    std::vector<Cell> cell;
    std::array<std::vector<double>, 3> lo, hi;
    std::vector<std::uint32_t> item;
  };
  // Entries [first, last) of the sorted boxes, holding the runs of the cells x_lo..x_hi of
  // row (y, z), each run once (and maybe entries of other cells, which the sweep skips).
  struct RowRange {
    std::uint32_t first, last;
    std::int32_t y, z, x_lo, x_hi;
  };
  // f(k, m) for every box m of the cells x_lo..x_hi of row (y, z) that overlaps `box`, and in
  // k's own cell only m > k. Consecutive runs (a row in the dense layout) are swept as one.
  template <class F>
  void report_row(std::uint32_t k, const Aabb& box, const Cell& own, std::int32_t y, std::int32_t z,
                  std::int32_t x_lo, std::int32_t x_hi, F& f) const;
  template <class F>
  void report_range(std::uint32_t k, const Aabb& box, const Cell& own, const RowRange& r,
                    F& f) const;

  SpatialHash hash_;
  SortedBoxes sorted_;
  std::vector<Item> items_;
  std::vector<std::uint32_t> oversized_;      // increasing
  std::vector<std::uint8_t> oversized_flag_;  // per item
  std::vector<Cell> corner_;                  // per item: the cell of its lower corner
};

template <class F>
void BoxPairHash::report_range(std::uint32_t k, const Aabb& box, const Cell& own, const RowRange& r,
                               F& f) const {
  const SortedBoxes& s = sorted_;
  constexpr std::uint32_t kChunk = 64;
  std::array<std::uint32_t, kChunk> hits;
  for (std::uint32_t begin = r.first; begin < r.last; begin += kChunk) {
    const std::uint32_t end = std::min(r.last, begin + kChunk);
    std::uint32_t n = 0;
    for (std::uint32_t e = begin; e < end; ++e) {
      const std::uint32_t m = s.item[e];
      const Cell& c = s.cell[e];
      const bool hit = (c.y == r.y) & (c.z == r.z) & (r.x_lo <= c.x) & (c.x <= r.x_hi) &
                       (!(c == own) | (m > k)) & (s.lo[0][e] <= box.hi.x()) &
                       (box.lo.x() <= s.hi[0][e]) & (s.lo[1][e] <= box.hi.y()) &
                       (box.lo.y() <= s.hi[1][e]) & (s.lo[2][e] <= box.hi.z()) &
                       (box.lo.z() <= s.hi[2][e]);
      hits[n] = m;
      n += hit;
    }
    for (std::uint32_t i = 0; i < n; ++i) f(k, hits[i]);
  }
}

template <class F>
void BoxPairHash::report_row(std::uint32_t k, const Aabb& box, const Cell& own, std::int32_t y,
                             std::int32_t z, std::int32_t x_lo, std::int32_t x_hi, F& f) const {
  RowRange r{0, 0, y, z, 0, -1};
  for (std::int32_t x = x_lo; x <= x_hi; ++x) {
    const auto [first, last] = hash_.bucket_run({x, y, z});
    if (first == last) continue;
    if (first == r.last && r.x_lo <= r.x_hi) {
      r.last = last;  // the next bucket in memory (the dense layout's row): one sweep
      r.x_hi = x;
      continue;
    }
    if (r.x_lo <= r.x_hi) report_range(k, box, own, r, f);
    r = {first, last, y, z, x, x};
  }
  if (r.x_lo <= r.x_hi) report_range(k, box, own, r, f);
}

template <class F>
void BoxPairHash::for_each_overlapping_pair(F&& f) const {
  const double reach = hash_.cell_size();
  std::size_t next_oversized = 0;
  for (std::uint32_t k = 0; k < items_.size(); ++k) {
    const Aabb& box = items_[k].box;
    if (next_oversized < oversized_.size() && oversized_[next_oversized] == k) {
      // Against every box: the hashed ones, and the oversized ones after it.
      ++next_oversized;
      for (std::uint32_t m = 0; m < items_.size(); ++m) {
        if (m == k || !items_[m].box.overlaps(box)) continue;
        if (!oversized_flag_[m] || m > k) f(k, m);
      }
      continue;
    }
    const Cell own = corner_[k];
    const Cell lo = hash_.cell_of(box.lo - Eigen::Vector3d::Constant(reach));
    const Cell hi = hash_.cell_of(box.hi);
    for (std::int32_t z = own.z; z <= hi.z; ++z) {
      for (std::int32_t y = z == own.z ? own.y : lo.y; y <= hi.y; ++y) {
        report_row(k, box, own, y, z, z == own.z && y == own.y ? own.x : lo.x, hi.x, f);
      }
    }
  }
}

// The smallest prime >= n (n >= 2 gives n or more; 0 and 1 give 2).
std::size_t next_prime(std::size_t n);

}  // namespace odestudy
