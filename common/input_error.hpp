#pragma once
// Bad user input: the file, the JSON pointer of the offending key and what was expected.
// main() turns it into one line on standard error and exit status 2.
#include <stdexcept>
#include <string>

namespace sph {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string pointer, std::string expected)
      : std::runtime_error(format(file, pointer, expected)),
        m_file(std::move(file)), m_pointer(std::move(pointer)), m_expected(std::move(expected)) {}
  const std::string& file() const { return m_file; }
  const std::string& pointer() const { return m_pointer; }
  const std::string& expected() const { return m_expected; }

 private:
  static std::string format(const std::string& f, const std::string& p, const std::string& e) {
    std::string s = f.empty() ? "input" : f;
    if (!p.empty()) s += ": " + p;
    return s + ": " + e;
  }
  std::string m_file, m_pointer, m_expected;
};

// A broken internal invariant (a bug, not bad input).
#define SPH_CHECK(cond, msg)                                                                 \
  do {                                                                                       \
    if (!(cond)) throw std::logic_error(std::string("check failed: ") + #cond + ": " + (msg)); \
  } while (0)

}  // namespace sph
