// A spring's result added to (or, with `j_side`, subtracted from) a particle o: its x and y in
// the lanes of one SSE2 register xy, its z in the low lane of z, as the scalar code adds them.
// Included by spring_kernels.cpp and spring_kernels_avx2.cpp inside their unnamed namespaces,
// before their LaneOps, so that each version compiles its own copy (see spring_lanes.inc).
inline void add_to_particle(double* o, __m128d xy, __m128d z, bool j_side) {
  const __m128d oxy = _mm_loadu_pd(o);
  _mm_storeu_pd(o, j_side ? _mm_sub_pd(oxy, xy) : _mm_add_pd(oxy, xy));
  const __m128d oz = _mm_load_sd(o + 2);
  _mm_store_sd(o + 2, j_side ? _mm_sub_sd(oz, z) : _mm_add_sd(oz, z));
}
