#include "common/vtk.hpp"

#include <sstream>

namespace sph {

template <int D>
std::string vtk_snapshot(const State<D>& s) {
  std::ostringstream o;
  o.precision(7);
  const Index n = s.fluid.size();
  o << "# vtk DataFile Version 3.0\nsphbench fluid particles t=" << s.t << "\nASCII\nDATASET POLYDATA\n";
  auto vec3 = [&](const Vec<D>& v) {
    o << v[0] << ' ' << v[1] << ' ' << (D == 3 ? v[D - 1] : Real(0)) << '\n';
  };
  o << "POINTS " << n << " float\n";
  for (Index i = 0; i < n; ++i) vec3(s.fluid.x[i]);
  o << "VERTICES " << n << ' ' << 2 * n << '\n';
  for (Index i = 0; i < n; ++i) o << "1 " << i << '\n';
  o << "POINT_DATA " << n << "\nVECTORS velocity float\n";
  for (Index i = 0; i < n; ++i) vec3(s.fluid.v[i]);
  o << "SCALARS density float 1\nLOOKUP_TABLE default\n";
  for (Index i = 0; i < n; ++i) o << s.fluid.rho[i] << '\n';
  o << "SCALARS pressure float 1\nLOOKUP_TABLE default\n";
  for (Index i = 0; i < n; ++i) o << s.fluid.p[i] << '\n';
  o << "SCALARS id int 1\nLOOKUP_TABLE default\n";
  for (Index i = 0; i < n; ++i) o << s.fluid.id[i] << '\n';
  return o.str();
}

template std::string vtk_snapshot<2>(const State<2>&);
template std::string vtk_snapshot<3>(const State<3>&);

}  // namespace sph
