// The arithmetic throughputs of one core with the registers of one version of the spring
// kernels (problems/network/spring_kernels.hpp): included by bench_support.cpp (SSE2, two
// doubles a register) and arithmetic_avx2.cpp (AVX2, four), each inside an unnamed namespace
// after defining Lanes, kLanes, load, store, lane_sqrt and lane_divide, so that nothing here is
// shared between the two. Timed with clock_gettime (no inline library code).

double now_seconds() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The median of five timed runs.
template <class F>
double median_of_five(const F& run) {
  double t[5];
  for (double& s : t) {
    const double start = now_seconds();
    run();
    s = now_seconds() - start;
  }
  for (int i = 1; i < 5; ++i) {  // insertion sort: no library template instantiated here
    for (int k = i; k > 0 && t[k] < t[k - 1]; --k) {
      const double u = t[k];
      t[k] = t[k - 1];
      t[k - 1] = u;
    }
  }
  return t[2];
}

// a = a * b + c on an L1-resident array, repeated: independent chains, 2 flops an element.
double multiply_add_throughput() {
  constexpr int n = 512;
  constexpr int rounds = 20000;
  alignas(64) double a[n];
  for (double& e : a) e = 1.0;
  const Lanes b = splat(0.999999), c = splat(1e-7);
  const double t = median_of_five([&] {
    for (int r = 0; r < rounds; ++r) {
      for (int i = 0; i < n; i += kLanes) store(a + i, load(a + i) * b + c);
      asm volatile("" : : "r"(a) : "memory");
    }
  });
  return 2.0 * n * rounds / t;
}

// One operation an element, kLanes at a time, on an L1-resident array, repeated.
template <class Op>
double lane_throughput(const Op& op) {
  constexpr int n = 512;
  constexpr int rounds = 4000;
  alignas(64) double a[n], b[n];
  for (int i = 0; i < n; ++i) a[i] = 1.5, b[i] = 0.0;
  const double t = median_of_five([&] {
    for (int r = 0; r < rounds; ++r) {
      for (int i = 0; i < n; i += kLanes) store(b + i, op(load(a + i)));
      asm volatile("" : : "r"(b) : "memory");
    }
  });
  return static_cast<double>(n) * rounds / t;
}

Arithmetic measure_arithmetic() {
  return {multiply_add_throughput(), lane_throughput([](Lanes x) { return lane_sqrt(x); }),
          lane_throughput([](Lanes x) { return splat(1.0) / x; })};
}
