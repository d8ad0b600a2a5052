// Snapshot files (common/vtk.hpp): a small state's .vtp parsed back from its bytes, header
// offsets, block byte counts and values, in 2D and 3D; the .pvd collection's entries.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <map>
#include <regex>
#include <string>

#include "common/vtk.hpp"

using namespace sph;

namespace {

template <int D>
State<D> small_state(Index n) {
  State<D> s;
  s.t = 0.12345678901234567;
  s.fluid.resize(n);
  for (Index i = 0; i < n; ++i) {
    for (int d = 0; d < D; ++d) {
      s.fluid.x[i][d] = Real(0.25) * Real(i) - Real(0.5) * Real(d) + Real(1e-3);
      s.fluid.v[i][d] = Real(-1.5) + Real(i) * Real(0.75) + Real(d);
    }
    s.fluid.rho[i] = Real(1000) + Real(i) * Real(0.125);
    s.fluid.p[i] = Real(i) * Real(i) * Real(3.5);
    s.fluid.id[i] = 7 * (n - i) + 3;  // reordered ids, not the slot index
  }
  return s;
}

// One DataArray of the header: its attributes.
using Attributes = std::map<std::string, std::string>;

std::vector<Attributes> data_arrays(const std::string& header) {
  std::vector<Attributes> out;
  const std::regex element("<DataArray([^>]*)>"), attribute("([A-Za-z_]+)=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(header.begin(), header.end(), element); it != std::sregex_iterator(); ++it) {
    const std::string attrs = (*it)[1];
    Attributes a;
    for (auto jt = std::sregex_iterator(attrs.begin(), attrs.end(), attribute); jt != std::sregex_iterator(); ++jt)
      a[(*jt)[1]] = (*jt)[2];
    out.push_back(a);
  }
  return out;
}

template <class T>
T read_at(const std::string& file, size_t pos) {
  EXPECT_LE(pos + sizeof(T), file.size());
  T v;
  std::memcpy(&v, file.data() + pos, sizeof v);
  return v;
}

// The values of one appended array, checking its byte count against n tuples of `components`.
template <class T>
std::vector<T> block(const std::string& file, size_t data_start, const Attributes& a, size_t n, size_t components) {
  const size_t offset = std::stoull(a.at("offset"));
  const auto bytes = read_at<std::uint64_t>(file, data_start + offset);
  EXPECT_EQ(bytes, n * components * sizeof(T)) << a.at("Name");
  std::vector<T> v(n * components);
  for (size_t k = 0; k < v.size(); ++k) v[k] = read_at<T>(file, data_start + offset + 8 + k * sizeof(T));
  return v;
}

template <int D>
void check_snapshot(Index n) {
  const State<D> s = small_state<D>(n);
  const std::string file = vtp_snapshot(s);
  const std::string marker = "<AppendedData encoding=\"raw\">\n_";
  const size_t at = file.find(marker);
  ASSERT_NE(at, std::string::npos);
  const size_t data_start = at + marker.size();  // offsets count from the byte after '_'
  const std::string header = file.substr(0, at);
  EXPECT_EQ(header.rfind("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
                         "byte_order=\"LittleEndian\" header_type=\"UInt64\">", 0), 0u);
  EXPECT_NE(header.find("<Piece NumberOfPoints=\"" + std::to_string(n) + "\" NumberOfVerts=\"" + std::to_string(n) + "\""),
            std::string::npos);
  // The state's time, to double precision, in the dataset's FieldData (before the Piece).
  const size_t time_at = header.find("<PolyData>\n    <FieldData>\n      <DataArray type=\"Float64\" Name=\"TimeValue\" "
                                     "NumberOfTuples=\"1\" format=\"ascii\">0.12345678901234566</DataArray>");
  EXPECT_NE(time_at, std::string::npos);
  EXPECT_LT(time_at, header.find("<Piece"));

  const std::vector<Attributes> arrays = data_arrays(header);
  ASSERT_EQ(arrays.size(), 8u);  // TimeValue, Points, connectivity, offsets, velocity, density, pressure, id
  const std::string real = sizeof(Real) == 4 ? "Float32" : "Float64";
  std::map<std::string, Attributes> by_name;
  for (size_t k = 2; k < arrays.size(); ++k) by_name[arrays[k].at("Name")] = arrays[k];
  const Attributes& points = arrays[1];
  EXPECT_EQ(points.count("Name"), 0u);
  EXPECT_EQ(points.at("type"), real);
  EXPECT_EQ(points.at("NumberOfComponents"), "3");
  for (auto name : {"velocity", "density", "pressure"}) EXPECT_EQ(by_name.at(name).at("type"), real) << name;
  for (auto name : {"connectivity", "offsets", "id"}) EXPECT_EQ(by_name.at(name).at("type"), "Int64") << name;
  for (size_t k = 1; k < arrays.size(); ++k) EXPECT_EQ(arrays[k].at("format"), "appended");

  const auto x = block<Real>(file, data_start, points, size_t(n), 3);
  const auto v = block<Real>(file, data_start, by_name.at("velocity"), size_t(n), 3);
  const auto rho = block<Real>(file, data_start, by_name.at("density"), size_t(n), 1);
  const auto p = block<Real>(file, data_start, by_name.at("pressure"), size_t(n), 1);
  const auto conn = block<std::int64_t>(file, data_start, by_name.at("connectivity"), size_t(n), 1);
  const auto offs = block<std::int64_t>(file, data_start, by_name.at("offsets"), size_t(n), 1);
  const auto id = block<std::int64_t>(file, data_start, by_name.at("id"), size_t(n), 1);
  for (Index i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      const Real xe = c < D ? s.fluid.x[i][c] : Real(0), ve = c < D ? s.fluid.v[i][c] : Real(0);
      EXPECT_EQ(x[3 * i + c], xe) << "point " << i << " component " << c;
      EXPECT_EQ(v[3 * i + c], ve) << "velocity " << i << " component " << c;
    }
    EXPECT_EQ(rho[i], s.fluid.rho[i]);
    EXPECT_EQ(p[i], s.fluid.p[i]);
    EXPECT_EQ(id[i], s.fluid.id[i]);
    EXPECT_EQ(conn[i], i);
    EXPECT_EQ(offs[i], i + 1);
  }
  // The blocks are contiguous in header order, and the file closes after the last one.
  size_t expected_offset = 0;
  for (size_t k = 1; k < arrays.size(); ++k) {
    EXPECT_EQ(std::stoull(arrays[k].at("offset")), expected_offset) << k;
    expected_offset += 8 + read_at<std::uint64_t>(file, data_start + expected_offset);
  }
  EXPECT_EQ(file.substr(data_start + expected_offset), "\n  </AppendedData>\n</VTKFile>\n");
}

}  // namespace

TEST(VtpSnapshot, ParsesBack2D) { check_snapshot<2>(5); }
TEST(VtpSnapshot, ParsesBack3D) { check_snapshot<3>(6); }
TEST(VtpSnapshot, EmptyFluid) { check_snapshot<3>(0); }

TEST(PvdCollection, ListsEveryEntryWithItsTime) {
  const std::vector<CollectionEntry> entries = {{0.0, "run.snapshots/t000.00000.vtp"},
                                                {0.1, "run.snapshots/t000.10000.vtp"},
                                                {2.5, "a&b \"c\" <d>.snapshots/t002.50000.vtp"}};
  const std::string pvd = pvd_collection(entries);
  EXPECT_EQ(pvd.rfind("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">", 0),
            0u);
  const std::regex dataset("<DataSet timestep=\"([^\"]*)\" group=\"\" part=\"0\" file=\"([^\"]*)\"/>");
  std::vector<std::pair<double, std::string>> got;
  for (auto it = std::sregex_iterator(pvd.begin(), pvd.end(), dataset); it != std::sregex_iterator(); ++it)
    got.emplace_back(std::stod((*it)[1]), (*it)[2]);
  ASSERT_EQ(got.size(), entries.size());
  for (size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(got[k].first, entries[k].time);
    EXPECT_EQ(got[k].second, entries[k].file);
  }
  EXPECT_EQ(got[2].second, "a&amp;b &quot;c&quot; &lt;d&gt;.snapshots/t002.50000.vtp");
  EXPECT_NE(pvd.find("</Collection>\n</VTKFile>\n"), std::string::npos);
}
