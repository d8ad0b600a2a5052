#include "common/neighbour_search.hpp"

#include <cmath>
#include <limits>

#include "common/input_error.hpp"
#include "common/parallel.hpp"

#include <omp.h>
#include <cstring>

namespace sph {

namespace {

// Two passes over the queries (count, then fill), each parallel over queries and writing only
// its own rows: no atomics, and the output does not depend on the thread count.
template <class ForEach>
void fill_rows(Index nq, NeighbourList& out, ForEach&& for_each) {
  out.offsets.assign(size_t(nq) + 1, 0);
  parallel_for(nq, [&](Index i) {
    Index c = 0;
    for_each(i, [&](Index) { ++c; });
    out.offsets[i + 1] = c;
  });
  for (Index i = 0; i < nq; ++i) out.offsets[i + 1] += out.offsets[i];
  out.indices.resize(size_t(out.offsets[nq]));
  parallel_for(nq, [&](Index i) {
    Index* dst = out.indices.data() + out.offsets[i];
    for_each(i, [&](Index j) { *dst++ = j; });
  });
}

}  // namespace

template <int D>
typename GridSearch<D>::Cell GridSearch<D>::cell_of(const Vec<D>& p) const {
  Cell c;
  for (int d = 0; d < D; ++d) {
    const double v = std::floor((double(p[d]) - m_lo[d]) / m_cell);
    // Far-away points clamp to just outside the grid (they then meet no cell).
    c[d] = (long long)std::max(-2.0, std::min(v, double(m_dims[d]) + 1.0));
  }
  return c;
}

template <int D>
long long GridSearch<D>::linear(const Cell& c) const {
  long long k = 0;
  for (int d = D - 1; d >= 0; --d) k = k * m_dims[d] + c[d];
  return k;
}

template <int D>
void GridSearch<D>::build(const Vec<D>* points, Index n) {
  m_points = points;
  m_n = n;
  m_sorted.resize(size_t(n));
  Eigen::Matrix<double, D, 1> lo, hi;
  lo.setConstant(0);
  hi.setConstant(0);
  if (n > 0) {
    lo.setConstant(std::numeric_limits<double>::max());
    hi.setConstant(std::numeric_limits<double>::lowest());
    for (Index i = 0; i < n; ++i)
      for (int d = 0; d < D; ++d) {
        SPH_CHECK(std::isfinite(points[i][d]), "neighbour search got a non-finite position");
        lo[d] = std::min(lo[d], double(points[i][d]));
        hi[d] = std::max(hi[d], double(points[i][d]));
      }
  }
  m_lo = lo;
  // Cells slightly larger than the radius, so that rounding can never put a pair within the
  // radius more than one cell apart. If the points are spread so thinly that the grid would
  // outgrow memory, the cells grow (still correct, only slower).
  m_cell = double(this->m_radius) * (1.0 + 1e-5);
  const double max_cells = 4.0 * double(n) + 4096.0;
  while (true) {
    double cells = 1;
    for (int d = 0; d < D; ++d) {
      m_dims[d] = (long long)std::floor((hi[d] - lo[d]) / m_cell) + 1;
      cells *= double(m_dims[d]);
    }
    if (cells <= max_cells) break;
    m_cell *= std::pow(cells / max_cells, 1.0 / D) * 1.01;
  }
  long long cells = 1;
  for (int d = 0; d < D; ++d) cells *= m_dims[d];
  // Counting sort by cell: stable, so equal cells keep index order.
  std::vector<long long> key(static_cast<size_t>(n));
  parallel_for(n, [&](Index i) { key[i] = linear(cell_of(points[i])); });
  m_cell_start.assign(size_t(cells) + 1, 0);
  for (Index i = 0; i < n; ++i) ++m_cell_start[key[i] + 1];
  for (long long c = 0; c < cells; ++c) m_cell_start[c + 1] += m_cell_start[c];
  std::vector<Index> fill(m_cell_start.begin(), m_cell_start.end() - 1);
  for (Index i = 0; i < n; ++i) m_sorted[fill[key[i]]++] = i;
  m_identity = true;
  for (Index k = 0; k < n && m_identity; ++k) m_identity = m_sorted[k] == k;
}

template <int D>
void GridSearch<D>::adopt_cell_order(const Vec<D>* permuted_points) {
  m_points = permuted_points;
  for (Index k = 0; k < m_n; ++k) m_sorted[k] = k;
  m_identity = true;
}

// One pass: each thread takes a contiguous block of queries and appends their neighbours to
// its own buffer, the row lengths go to offsets; then the buffers are copied into place. Rows do
// not depend on the blocking, so the output does not depend on the thread count.
template <int D>
void GridSearch<D>::query(const Vec<D>* q, Index nq, bool exclude_self, NeighbourList& out) const {
  out.offsets.resize(size_t(nq) + 1);
  out.offsets[0] = 0;
  const int threads = omp_get_max_threads();
  if (int(m_scratch.size()) < threads) m_scratch.resize(size_t(threads));
  std::vector<Index> first(size_t(threads), 0);
  std::vector<size_t> fill(size_t(threads), 0);
  int used = 1;
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const Index lo = Index(std::int64_t(nq) * t / nt), hi = Index(std::int64_t(nq) * (t + 1) / nt);
    first[t] = lo;
#pragma omp single nowait
    used = nt;
    // Every candidate is written and the write position advances only for a neighbour: no
    // branch on the distance test (it is taken for a fraction of the candidates that a branch
    // predictor cannot learn). buf is kept at its size; `pos` is the fill.
    std::vector<Index>& buf = m_scratch[t];
    size_t pos = 0;
    const Real r2 = this->m_radius * this->m_radius;
    for (Index i = lo; i < hi; ++i) {
      const size_t before = pos;
      const Vec<D> qi = q[i];
      const Index self = exclude_self ? i : Index(-1);
      for_each_range(qi, [&](Index s0, Index s1) {
        if (pos + size_t(s1 - s0) > buf.size()) buf.resize(std::max(2 * buf.size(), pos + size_t(s1 - s0)) + 64);
        Index* dst = buf.data();
        if (m_identity) {
          for (Index j = s0; j < s1; ++j) {
            dst[pos] = j;
            pos += size_t(((qi - m_points[j]).squaredNorm() <= r2) & (j != self));
          }
        } else {
          for (Index k = s0; k < s1; ++k) {
            const Index j = m_sorted[k];
            dst[pos] = j;
            pos += size_t(((qi - m_points[j]).squaredNorm() <= r2) & (j != self));
          }
        }
      });
      out.offsets[i + 1] = Index(pos - before);
    }
    fill[t] = pos;
  }
  for (Index i = 0; i < nq; ++i) out.offsets[i + 1] += out.offsets[i];
  out.indices.resize(size_t(out.offsets[nq]));
#pragma omp parallel for schedule(static, 1) num_threads(used)
  for (int t = 0; t < used; ++t) {
    if (fill[t] > 0) std::memcpy(out.indices.data() + out.offsets[first[t]], m_scratch[t].data(), fill[t] * sizeof(Index));
  }
}

template <int D>
void BruteForceSearch<D>::query(const Vec<D>* q, Index nq, bool exclude_self, NeighbourList& out) const {
  const Real r2 = this->m_radius * this->m_radius;
  fill_rows(nq, out, [&](Index i, auto&& emit) {
    for (Index j = 0; j < m_n; ++j)
      if (!(exclude_self && j == i) && (q[i] - m_points[j]).squaredNorm() <= r2) emit(j);
  });
}

template class GridSearch<2>;
template class GridSearch<3>;
template class BruteForceSearch<2>;
template class BruteForceSearch<3>;

}  // namespace sph
