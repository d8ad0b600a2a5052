#pragma once
// The fuzz target of the scenario and matrix loaders, shared by the libFuzzer build
// (scripts/fuzz.sh, clang) and the corpus replay that CTest runs (replay_main.cpp, the project's
// compiler).
//
// Scenario input: the bytes of a scenario file, optionally preceded by lines "#set key=value",
// each a `sphbench run --set` override applied after parsing, in order. The input is loaded the
// way sph::load_scenario loads a file (parse_json_text, top-level object check, apply_override,
// parse_scenario) and what it resolves to is checked for sanity.
//
// Matrix input: a first line "#matrix", the bytes of a matrix file (sphbench.matrix/1, read as
// fuzz/matrix.json), then any number of scenario files it may name, each after a line
// "#file NAME" (read as fuzz/NAME). The matrix is loaded the way sph::load_matrix loads a file
// (sph::parse_matrix), with its scenarios served from the input, never from the disk; every cell
// is checked for sanity (a unique, file-safe id, a runnable spec).
//
// Contract: returns normally when the input loads or is rejected with sph::InputError (bad input,
// the expected outcome for most inputs). Any other exception escapes: a finding, as is a crash, a
// sanitizer report or a hang.
#include <cstddef>
#include <cstdint>

namespace sph {

void fuzz_scenario_input(const std::uint8_t* data, std::size_t size);

}  // namespace sph
