#include "common/state.hpp"

#include "common/parallel.hpp"

namespace sph {

template <int D>
void FluidParticles<D>::resize(Index n) {
  x.resize(size_t(n), Vec<D>::Zero());
  v.resize(size_t(n), Vec<D>::Zero());
  rho.resize(size_t(n), Real(0));
  p.resize(size_t(n), Real(0));
  id.resize(size_t(n), 0);
}

template <class T>
static void permute_array(std::vector<T>& a, const std::vector<Index>& order) {
  std::vector<T> out(a.size());
  parallel_for(Index(order.size()), [&](Index k) { out[k] = a[order[k]]; });
  a.swap(out);
}

template <int D>
void FluidParticles<D>::permute(const std::vector<Index>& order) {
  permute_array(x, order);
  permute_array(v, order);
  permute_array(rho, order);
  permute_array(p, order);
  permute_array(id, order);
}

template <int D>
void State<D>::init_boundary() {
  m_fluid_grid = GridSearch<D>(h);
  m_boundary_grid = GridSearch<D>(h);
  m_boundary_grid.build(boundary.x.data(), boundary.size());
  // The boundary is static: put it in cell order once, so that the fluid-boundary lists walk
  // it in memory order (and the grid needs no indirection).
  const std::vector<Index>& order = m_boundary_grid.cell_order();
  if (boundary.volume.size() == boundary.x.size()) permute_array(boundary.volume, order);
  if (boundary.body.size() != boundary.x.size()) boundary.body.assign(boundary.x.size(), 0);
  permute_array(boundary.body, order);
  permute_array(boundary.x, order);
  m_boundary_grid.adopt_cell_order(boundary.x.data());
  NeighbourList bb;
  m_boundary_grid.query(boundary.x.data(), boundary.size(), true, bb);
  // Volumes given by the sampler (lattice volumes) are kept; otherwise Akinci's.
  const bool akinci = boundary.volume.size() != boundary.x.size();
  boundary.volume.resize(boundary.x.size());
  boundary.psi.resize(boundary.x.size());
  parallel_for(boundary.size(), [&](Index b) {
    Real sum = kernel.W0();  // [Akinci12 eq. 4], self included
    for (Index k : bb.row(b)) sum += kernel.W((boundary.x[b] - boundary.x[k]).norm());
    if (akinci) boundary.volume[b] = Real(1) / sum;
    boundary.psi[b] = rho0 * boundary.volume[b];
  });
}

template <int D>
void State<D>::update_neighbours() {
  m_fluid_grid.build(fluid.x.data(), fluid.size());
  fluid.permute(m_fluid_grid.cell_order());
  m_fluid_grid.adopt_cell_order(fluid.x.data());
  m_fluid_grid.query(fluid.x.data(), fluid.size(), true, ff);
  m_boundary_grid.rebind(boundary.x.data());  // this State's boundary, also after a copy
  m_boundary_grid.query(fluid.x.data(), fluid.size(), false, fb);
}

template struct FluidParticles<2>;
template struct FluidParticles<3>;
template struct State<2>;
template struct State<3>;

}  // namespace sph
