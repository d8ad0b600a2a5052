#include "common/vtk.hpp"

#include <bit>
#include <charconv>
#include <cstdint>
#include <cstring>

#include "common/input_error.hpp"

namespace sph {

namespace {

static_assert(std::endian::native == std::endian::little,
              "the snapshot writer copies the host's bytes into a LittleEndian file");

constexpr const char* real_vtk_type = sizeof(Real) == 4 ? "Float32" : "Float64";

// The shortest text that reads back as v.
std::string format_double(double v) {
  char buf[40];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

// Text as an XML attribute value (between double quotes).
std::string xml_attribute(const std::string& text) {
  std::string o;
  for (char c : text) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

// Writes the bytes of v at p and returns the position after them.
template <class T>
char* put(char* p, T v) {
  std::memcpy(p, &v, sizeof v);
  return p + sizeof v;
}

}  // namespace

template <int D>
std::string vtp_snapshot(const State<D>& s) {
  const auto& f = s.fluid;
  const std::uint64_t n = std::uint64_t(f.size());
  const std::uint64_t rn = sizeof(Real) * n, ln = sizeof(std::int64_t) * n;
  // The appended blocks in file order: points, connectivity, offsets, velocity, density,
  // pressure, id; each a UInt64 byte count and its bytes.
  const std::uint64_t bytes[] = {3 * rn, ln, ln, 3 * rn, rn, rn, ln};
  std::uint64_t offset[7];
  std::uint64_t total = 0;
  for (int k = 0; k < 7; ++k) {
    offset[k] = total;
    total += sizeof(std::uint64_t) + bytes[k];
  }
  const std::string N = std::to_string(n), R = real_vtk_type;
  auto off = [&](int k) { return "format=\"appended\" offset=\"" + std::to_string(offset[k]) + "\"/>\n"; };
  std::string head;
  head += "<?xml version=\"1.0\"?>\n";
  head += "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
  head += "  <PolyData>\n";
  // The dataset's field data belongs to PolyData, before the Piece: VTK's reader ignores a
  // FieldData inside the Piece.
  head += "    <FieldData>\n";
  head += "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">" +
          format_double(s.t) + "</DataArray>\n";
  head += "    </FieldData>\n";
  head += "    <Piece NumberOfPoints=\"" + N + "\" NumberOfVerts=\"" + N +
          "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  head += "      <Points>\n";
  head += "        <DataArray type=\"" + R + "\" NumberOfComponents=\"3\" " + off(0);
  head += "      </Points>\n";
  head += "      <Verts>\n";
  head += "        <DataArray type=\"Int64\" Name=\"connectivity\" " + off(1);
  head += "        <DataArray type=\"Int64\" Name=\"offsets\" " + off(2);
  head += "      </Verts>\n";
  head += "      <PointData Vectors=\"velocity\" Scalars=\"density\">\n";
  head += "        <DataArray type=\"" + R + "\" Name=\"velocity\" NumberOfComponents=\"3\" " + off(3);
  head += "        <DataArray type=\"" + R + "\" Name=\"density\" " + off(4);
  head += "        <DataArray type=\"" + R + "\" Name=\"pressure\" " + off(5);
  head += "        <DataArray type=\"Int64\" Name=\"id\" " + off(6);
  head += "      </PointData>\n";
  head += "    </Piece>\n";
  head += "  </PolyData>\n";
  head += "  <AppendedData encoding=\"raw\">\n_";
  const std::string tail = "\n  </AppendedData>\n</VTKFile>\n";

  // One buffer of the file's size, filled in place (no second copy of the data).
  std::string out(head.size() + total + tail.size(), '\0');
  std::memcpy(out.data(), head.data(), head.size());
  char* p = out.data() + head.size();
  auto vec3 = [&](const std::vector<Vec<D>>& a) {
    p = put(p, bytes[0]);
    for (const Vec<D>& v : a) {
      p = put(p, v[0]);
      p = put(p, v[1]);
      p = put(p, D == 3 ? v[D - 1] : Real(0));
    }
  };
  auto scalars = [&](const std::vector<Real>& a) {
    p = put(p, rn);
    if (n) std::memcpy(p, a.data(), rn);
    p += rn;
  };
  vec3(f.x);
  p = put(p, ln);
  for (std::uint64_t i = 0; i < n; ++i) p = put(p, std::int64_t(i));
  p = put(p, ln);
  for (std::uint64_t i = 0; i < n; ++i) p = put(p, std::int64_t(i + 1));
  vec3(f.v);
  scalars(f.rho);
  scalars(f.p);
  p = put(p, ln);
  for (std::uint64_t i = 0; i < n; ++i) p = put(p, std::int64_t(f.id[i]));
  SPH_CHECK(p == out.data() + head.size() + total, "snapshot blocks do not fill their computed size");
  std::memcpy(p, tail.data(), tail.size());
  return out;
}

std::string pvd_collection(const std::vector<CollectionEntry>& entries) {
  std::string o = "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
                  "  <Collection>\n";
  for (const CollectionEntry& e : entries)
    o += "    <DataSet timestep=\"" + format_double(e.time) + "\" group=\"\" part=\"0\" file=\"" +
         xml_attribute(e.file) + "\"/>\n";
  o += "  </Collection>\n</VTKFile>\n";
  return o;
}

template std::string vtp_snapshot<2>(const State<2>&);
template std::string vtp_snapshot<3>(const State<3>&);

}  // namespace sph
