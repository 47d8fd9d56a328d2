// The job results' encoding (app/wire.hpp): what is decoded is bit for bit what was encoded,
// for the values that printing distinguishes (NaN payloads and signs, signed zeros,
// infinities, subnormals, the extremes of the integers), and bytes that are not one value are
// refused.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

#include "app/wire.hpp"

namespace {

using odestudy::app::wire::decode;
using odestudy::app::wire::encode;

struct Point {
  long steps = 0;
  double error = 0.0;
  std::optional<double> order;
  std::string note;
};

struct Row {
  std::string name;
  std::vector<Point> points;
  std::vector<std::pair<std::string, double>> parameters;
  std::optional<int> expected;
  bool used = false;
};

}  // namespace

template <>
struct odestudy::app::wire::Fields<Point> {
  template <class Io>
  static void apply(Io& io, Point& p) {
    io(p.steps, p.error, p.order, p.note);
  }
};

template <>
struct odestudy::app::wire::Fields<Row> {
  template <class Io>
  static void apply(Io& io, Row& r) {
    io(r.name, r.points, r.parameters, r.expected, r.used);
  }
};

namespace {

std::uint64_t bits(double d) {
  return std::bit_cast<std::uint64_t>(d);
}

TEST(Wire, DoublesKeepEveryBit) {
  const double quiet_nan_with_payload = std::bit_cast<double>(0x7ff8000000abcdefull);
  const double negative_nan = -std::numeric_limits<double>::quiet_NaN();
  for (double d : {0.0, -0.0, 1.0, -1.5, std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::min(),
                   std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::max(),
                   0.1, 1.0 / 3.0, quiet_nan_with_payload, negative_nan}) {
    const double back = decode<double>(encode(d));
    EXPECT_EQ(bits(back), bits(d)) << d;
  }
  // Little-endian whatever the host: 1.0 is 0x3ff0000000000000.
  EXPECT_EQ(encode(1.0), std::string("\0\0\0\0\0\0\xf0\x3f", 8));
}

TEST(Wire, IntegersStringsAndEnumsRoundTrip) {
  for (long v : {0L, 1L, -1L, std::numeric_limits<long>::min(), std::numeric_limits<long>::max()})
    EXPECT_EQ(decode<long>(encode(v)), v);
  EXPECT_EQ(decode<std::uint64_t>(encode(std::numeric_limits<std::uint64_t>::max())),
            std::numeric_limits<std::uint64_t>::max());
  const std::string with_nul("a\0b\xff", 4);
  EXPECT_EQ(decode<std::string>(encode(with_nul)), with_nul);
  enum class Status { ok, diverged, failed };
  EXPECT_EQ(decode<Status>(encode(Status::failed)), Status::failed);
  const std::vector<std::complex<double>> z = {{1.0, -2.0}, {-0.0, 3.5}};
  const auto zb = decode<std::vector<std::complex<double>>>(encode(z));
  ASSERT_EQ(zb.size(), 2u);
  EXPECT_EQ(bits(zb[1].real()), bits(-0.0));
  EXPECT_EQ(zb[0], z[0]);
  Eigen::VectorXd v(3);
  v << 1.0, -0.0, 1e-300;
  const auto vb = decode<Eigen::VectorXd>(encode(v));
  ASSERT_EQ(vb.size(), 3);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(bits(vb[i]), bits(v[i]));
}

TEST(Wire, StructuresRoundTripThroughTheirFields) {
  Row r;
  r.name = "cloth rk4";
  r.points = {{16, 0.5, std::nullopt, "pre-asymptotic"},
              {32, std::numeric_limits<double>::quiet_NaN(), 1.98, ""}};
  r.parameters = {{"ks", 1e4}, {"n", 8}};
  r.expected = 4;
  r.used = true;
  const Row b = decode<Row>(encode(r));
  EXPECT_EQ(b.name, r.name);
  ASSERT_EQ(b.points.size(), 2u);
  EXPECT_EQ(b.points[0].steps, 16);
  EXPECT_FALSE(b.points[0].order.has_value());
  EXPECT_EQ(b.points[0].note, "pre-asymptotic");
  EXPECT_TRUE(std::isnan(b.points[1].error));
  EXPECT_EQ(b.points[1].order, 1.98);
  EXPECT_EQ(b.parameters, r.parameters);
  EXPECT_EQ(b.expected, 4);
  EXPECT_TRUE(b.used);
  EXPECT_EQ(encode(b), encode(r));
}

TEST(Wire, BytesThatAreNotOneValueAreRefused) {
  const std::string bytes = encode(std::string("twelve bytes"));
  EXPECT_THROW(decode<std::string>(bytes.substr(0, bytes.size() - 1)), std::runtime_error);
  EXPECT_THROW(decode<std::string>(bytes + "x"), std::runtime_error);
  EXPECT_THROW(decode<double>(std::string(7, '\0')), std::runtime_error);
  // A length beyond the end (a corrupt or foreign message) is refused before any allocation.
  EXPECT_THROW(decode<std::vector<double>>(encode(std::uint64_t{1} << 60)), std::runtime_error);
}

}  // namespace
