#pragma once
// Writing results: atomic file writes (temporary file in the same folder, fsync, rename), so
// that an interrupted run leaves either the whole file or none; and the context block.
#include <string>

#include "common/json_reader.hpp"
#include "common/types.hpp"

namespace sph {

inline constexpr const char* result_schema = "sphbench.result/1";

// Writes text to path atomically; creates missing parent folders. Throws InputError naming
// the path when the folder cannot be created or written.
void write_file_atomic(const std::string& path, const std::string& text);
void write_json_atomic(const std::string& path, const Json& j);
// Checks up front that a file could be created at path (its folder exists or can be made, and
// is writable), without leaving anything behind. Throws InputError otherwise.
void check_writable(const std::string& path, const std::string& what);

// git commit, build type, compiler and flags, Real, CPU, threads, host, start time (UTC).
Json run_context(int threads);

std::string utc_now_iso();

}  // namespace sph
