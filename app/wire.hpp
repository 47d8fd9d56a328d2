// Job results as bytes, for the job layer (app/jobs.hpp): what a job computed in one process
// (a local worker, an MPI rank) travels to the process that prints it.
//
// One function per type lists its fields, and serves both directions:
//   template <> struct Fields<Row> {
//     template <class Io> static void apply(Io& io, Row& r) { io(r.name, r.value, r.points); }
//   };
// Writer reads the fields and appends them; Reader reads them back in the same order. Doubles
// travel as their 64 bits (NaN payloads, infinities and signed zeros included) and integers as
// 64-bit two's complement, both little-endian whatever the host; strings and sequences carry
// their length. So a decoded result is bit for bit the one computed, and the output printed
// from it byte for byte that of a serial run.
#pragma once

#include <Eigen/Core>

#include <bit>
#include <complex>
#include <concepts>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace odestudy::app::wire {

// Specialized for each structure that travels (next to the code that computes it).
template <class T>
struct Fields;

class Writer {
 public:
  template <class... T>
  void operator()(const T&... values) {
    (put(values), ...);
  }
  std::string take() { return std::move(bytes_); }

 private:
  void put_u64(std::uint64_t u) {
    for (int i = 0; i < 8; ++i) bytes_.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
  }
  void put(double d) { put_u64(std::bit_cast<std::uint64_t>(d)); }
  void put(bool b) { bytes_.push_back(b ? 1 : 0); }
  template <std::integral I>
  void put(I i) {
    put_u64(static_cast<std::uint64_t>(static_cast<std::int64_t>(i)));
  }
  template <class E>
  requires std::is_enum_v<E>
  void put(E e) { put(static_cast<std::underlying_type_t<E>>(e)); }
  void put(const std::string& s) {
    put(s.size());
    bytes_ += s;
  }
  void put(const std::complex<double>& z) {
    put(z.real());
    put(z.imag());
  }
  void put(const Eigen::VectorXd& v) {
    put(static_cast<std::int64_t>(v.size()));
    for (Eigen::Index i = 0; i < v.size(); ++i) put(v[i]);
  }
  template <class T>
  void put(const std::optional<T>& o) {
    put(o.has_value());
    if (o) put(*o);
  }
  template <class A, class B>
  void put(const std::pair<A, B>& p) {
    put(p.first);
    put(p.second);
  }
  template <class T>
  void put(const std::vector<T>& v) {
    put(v.size());
    for (const T& x : v) put(x);
  }
  template <class T>
  requires requires(Writer& w, T& t) { Fields<T>::apply(w, t); }
  void put(const T& t) {
    Fields<T>::apply(*this, const_cast<T&>(t));  // apply only reads through a Writer
  }

  std::string bytes_;
};

class Reader {
 public:
  explicit Reader(const std::string& bytes) : bytes_(bytes) {}
  template <class... T>
  void operator()(T&... values) {
    (get(values), ...);
  }
  // Every byte was read: the writer and the reader agreed on the fields.
  bool at_end() const { return at_ == bytes_.size(); }

 private:
  std::uint64_t get_u64() {
    need(8);
    std::uint64_t u = 0;
    for (int i = 0; i < 8; ++i)
      u |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes_[at_ + i])) << (8 * i);
    at_ += 8;
    return u;
  }
  std::size_t get_size() {
    const std::uint64_t n = get_u64();
    if (n > bytes_.size()) throw std::runtime_error("job result: a length beyond its end");
    return static_cast<std::size_t>(n);
  }
  void need(std::size_t n) const {
    if (bytes_.size() - at_ < n) throw std::runtime_error("job result: truncated");
  }
  void get(double& d) { d = std::bit_cast<double>(get_u64()); }
  void get(bool& b) {
    need(1);
    b = bytes_[at_++] != 0;
  }
  template <std::integral I>
  void get(I& i) {
    i = static_cast<I>(static_cast<std::int64_t>(get_u64()));
  }
  template <class E>
  requires std::is_enum_v<E>
  void get(E& e) {
    std::underlying_type_t<E> u{};
    get(u);
    e = static_cast<E>(u);
  }
  void get(std::string& s) {
    const std::size_t n = get_size();
    need(n);
    s.assign(bytes_, at_, n);
    at_ += n;
  }
  void get(std::complex<double>& z) {
    double re = 0.0, im = 0.0;
    get(re);
    get(im);
    z = {re, im};
  }
  void get(Eigen::VectorXd& v) {
    v.resize(static_cast<Eigen::Index>(get_size()));
    for (Eigen::Index i = 0; i < v.size(); ++i) get(v[i]);
  }
  template <class T>
  void get(std::optional<T>& o) {
    bool has = false;
    get(has);
    o.reset();
    if (has) get(o.emplace());
  }
  template <class A, class B>
  void get(std::pair<A, B>& p) {
    get(p.first);
    get(p.second);
  }
  template <class T>
  void get(std::vector<T>& v) {
    v.resize(get_size());
    for (T& x : v) get(x);
  }
  template <class T>
  requires requires(Reader& r, T& t) { Fields<T>::apply(r, t); }
  void get(T& t) { Fields<T>::apply(*this, t); }

  const std::string& bytes_;
  std::size_t at_ = 0;
};

template <class T>
std::string encode(const T& value) {
  Writer w;
  w(value);
  return w.take();
}

// Throws std::runtime_error when the bytes are not exactly one T.
template <class T>
T decode(const std::string& bytes) {
  T value{};
  Reader r(bytes);
  r(value);
  if (!r.at_end()) throw std::runtime_error("job result: bytes left over");
  return value;
}

}  // namespace odestudy::app::wire
