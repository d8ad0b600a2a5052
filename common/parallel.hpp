#pragma once
// Parallel loops with results independent of the thread count: every particle writes only its
// own slot, and reductions sum fixed-size blocks in a fixed order.
#include <algorithm>
#include <array>
#include <vector>

#include "common/types.hpp"

namespace sph {

// Calls f(i) for i in [0, n), in parallel (OpenMP, static schedule).
template <class F>
inline void parallel_for(Index n, F&& f) {
#pragma omp parallel for schedule(static)
  for (Index i = 0; i < n; ++i) f(i);
}

inline constexpr Index reduction_block = 1024;

// Sum of value(i) over [0, n) in double, deterministic for any thread count. value(i) is called
// once per i, in parallel, so it may also write slot i (a pass and its reduction in one loop).
template <class F>
inline double deterministic_sum(Index n, F&& value) {
  const Index blocks = (n + reduction_block - 1) / reduction_block;
  std::vector<double> partial(static_cast<size_t>(blocks), 0.0);
#pragma omp parallel for schedule(static)
  for (Index b = 0; b < blocks; ++b) {
    double s = 0;
    const Index end = std::min(n, (b + 1) * reduction_block);
    for (Index i = b * reduction_block; i < end; ++i) s += double(value(i));
    partial[b] = s;
  }
  double s = 0;
  for (double p : partial) s += p;
  return s;
}

// Several sums (and maxima) of one pass: acc(a, i) adds particle i's values into the block's
// accumulator a (a copy of zero), and the blocks are folded in order with total.fold(a). With
// sums in double added one particle at a time within a block and block by block in fold, each
// sum is bit for bit the deterministic_sum of its values; a maximum is order-independent. One
// parallel region instead of one per quantity.
template <class Acc, class F>
inline Acc deterministic_reduce(Index n, const Acc& zero, F&& acc) {
  const Index blocks = (n + reduction_block - 1) / reduction_block;
  std::vector<Acc> partial(static_cast<size_t>(blocks), zero);
#pragma omp parallel for schedule(static)
  for (Index b = 0; b < blocks; ++b) {
    Acc a = zero;
    const Index end = std::min(n, (b + 1) * reduction_block);
    for (Index i = b * reduction_block; i < end; ++i) acc(a, i);
    partial[b] = a;
  }
  Acc total = zero;
  for (const Acc& a : partial) total.fold(a);
  return total;
}

// K sums and one maximum of non-negative values: a block accumulator for deterministic_reduce
// (the one-pass metrics, the iterative solvers' stop rules).
template <int K>
struct SumsAndMax {
  std::array<double, K> sum{};
  double max = 0;
  void fold(const SumsAndMax& a) {
    for (int k = 0; k < K; ++k) sum[size_t(k)] += a.sum[size_t(k)];
    max = std::max(max, a.max);
  }
};

// Maximum of value(i) over [0, n) (order-independent), or lowest if n == 0.
template <class F>
inline double parallel_max(Index n, F&& value, double lowest = 0.0) {
  double m = lowest;
#pragma omp parallel for schedule(static) reduction(max : m)
  for (Index i = 0; i < n; ++i) m = std::max(m, double(value(i)));
  return m;
}

}  // namespace sph
