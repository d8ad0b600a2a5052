#pragma once
// Strict reading of JSON input files. A JsonReader visits a document, records every key it
// reads, and finish() rejects what is left, naming the file and the JSON pointer (pbrt-v4
// reports unused parameters the same way). Every accessor checks the type and the range and
// throws InputError(file, pointer, what was expected).
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/input_error.hpp"

namespace sph {

using Json = nlohmann::ordered_json;

// Reads and parses a JSON file: missing, unreadable, empty or malformed files (with line and
// column) become InputError.
Json load_json_file(const std::string& path);
// Parses text; `file` names it in errors.
Json parse_json_text(const std::string& text, const std::string& file);

std::string pointer_token(const std::string& key);  // escapes ~ and / (RFC 6901)

class JsonReader {
 public:
  JsonReader(const Json& root, std::string file);

  // A view of the object at `pointer`. Keys are marked as used when read.
  class Object {
   public:
    bool has(const std::string& key) const;
    const Json& raw(const std::string& key) const;  // marks used; must exist
    std::string pointer(const std::string& key) const { return m_pointer + "/" + pointer_token(key); }
    const std::string& pointer() const { return m_pointer; }
    const std::string& file() const { return m_reader->m_file; }
    [[noreturn]] void fail(const std::string& key, const std::string& expected) const;

    Object object(const std::string& key) const;  // required object
    std::optional<Object> optional_object(const std::string& key) const;
    std::vector<Object> object_array(const std::string& key, bool allow_empty) const;

    std::string string(const std::string& key) const;
    std::string string_or(const std::string& key, const std::string& def) const;
    std::string enumeration(const std::string& key, const std::vector<std::string>& choices,
                            const std::string* def) const;
    // Finite number in [lo, hi] (open at lo when lo_open).
    double number(const std::string& key, double lo, double hi, bool lo_open = false) const;
    double number_or(const std::string& key, double def, double lo, double hi, bool lo_open = false) const;
    long long integer(const std::string& key, long long lo, long long hi) const;
    long long integer_or(const std::string& key, long long def, long long lo, long long hi) const;
    // Array of `length` finite numbers (length < 0: any length >= 1).
    std::vector<double> vector(const std::string& key, int length) const;
    std::vector<double> number_array(const std::string& key, double lo, double hi) const;
    // Marks a whole subtree as used (its content is checked elsewhere, e.g. solver parameters).
    void consume(const std::string& key) const;
    std::vector<std::string> keys() const;

   private:
    friend class JsonReader;
    Object(const JsonReader* r, const Json* j, std::string p) : m_reader(r), m_json(j), m_pointer(std::move(p)) {}
    const JsonReader* m_reader;
    const Json* m_json;
    std::string m_pointer;
  };

  Object root() const;
  // Throws InputError on the first key that was never read.
  void finish() const;
  const std::string& file() const { return m_file; }

 private:
  void mark(const std::string& pointer) const { m_used->insert(pointer); }
  void check_unused(const Json& j, const std::string& pointer) const;
  const Json* m_root;
  std::string m_file;
  std::shared_ptr<std::set<std::string>> m_used = std::make_shared<std::set<std::string>>();
};

// Short rendering of a JSON value for error messages.
std::string describe(const Json& j);

}  // namespace sph
