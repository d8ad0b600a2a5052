#pragma once
// Particle snapshots as VTK XML PolyData (.vtp) with raw appended binary data, and the ParaView
// collection (.pvd) that lists them with their times; ParaView and VTK's XML readers open both.
// A snapshot holds the fluid only: points (z = 0 in 2D), one vertex cell per particle, point data
// velocity [m/s], density [kg/m^3], pressure [Pa] and the stable particle id; the state's time [s]
// as the dataset's field TimeValue (in PolyData, before the Piece, where VTK reads it). Floating arrays are Float32 in the float build and Float64 in the double
// build; ids, connectivity and offsets are Int64; every block is a little-endian UInt64 byte count
// followed by its bytes, and a DataArray's offset counts from the byte after the '_' marker.
// References: VTK file formats (VTK User's Guide, "XML File Formats"); format agreed with the
// report's reader in the project's snapshot format note.
#include <string>
#include <vector>

#include "common/state.hpp"

namespace sph {

// The .vtp file of the state's fluid particles, as one buffer of the file's exact size.
template <int D>
std::string vtp_snapshot(const State<D>& s);

// One snapshot in a collection: its simulated time [s] and its file, relative to the .pvd's folder.
struct CollectionEntry {
  double time = 0;
  std::string file;
};

// The .pvd collection file listing the snapshots in the given order.
std::string pvd_collection(const std::vector<CollectionEntry>& entries);

}  // namespace sph
