// Replays fuzz inputs through the scenario fuzz target without libFuzzer, so that CI (any
// compiler) checks the committed corpus: sphbench_fuzz_replay FILE_OR_FOLDER...
// Exit status 0 when every input loads or gets an InputError, 1 on any other exception (a crash
// or a sanitizer report ends the process on its own), 2 when an argument cannot be read.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz/scenario_target.hpp"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (int k = 1; k < argc; ++k) {
    const fs::path p = argv[k];
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      for (auto& e : fs::recursive_directory_iterator(p))
        if (e.is_regular_file()) files.push_back(e.path());
    } else if (fs::is_regular_file(p, ec)) {
      files.push_back(p);
    } else {
      std::fprintf(stderr, "sphbench_fuzz_replay: %s: not a file or folder\n", argv[k]);
      return 2;
    }
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) {
    std::fprintf(stderr, "sphbench_fuzz_replay: no inputs\n");
    return 2;
  }
  int findings = 0;
  for (auto& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    try {
      sph::fuzz_scenario_input(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    } catch (const std::exception& e) {
      std::fprintf(stderr, "FINDING: %s: uncaught %s\n", f.c_str(), e.what());
      ++findings;
    }
  }
  std::printf("replayed %zu inputs, %d findings\n", files.size(), findings);
  return findings ? 1 : 0;
}
