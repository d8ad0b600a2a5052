#include "common/json_reader.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace sph {

namespace {

std::string type_name(const Json& j) {
  switch (j.type()) {
    case Json::value_t::null: return "null";
    case Json::value_t::boolean: return "a boolean";
    case Json::value_t::string: return "a string";
    case Json::value_t::array: return "an array";
    case Json::value_t::object: return "an object";
    case Json::value_t::binary: return "binary data";
    case Json::value_t::discarded: return "nothing";
    default: return "a number";
  }
}

std::string fmt_num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// Copying, comparing or writing a JSON value recurses once per level of nesting, and so does
// building one: the ordered object's storage copies its members when it grows. A deeply nested
// document (a few hundred kB of '[') would overflow the stack, so parsing stops at this depth; no
// sphbench file nests more than a few levels.
constexpr size_t max_json_depth = 100;

// Where the parser is: one frame per open object or array, with the member or the index being
// read. Shared by the parser's callback (which the parser copies) and parse_json_text.
struct ParsePosition {
  struct Frame {
    bool object;
    std::string key;   // the member being read (objects)
    size_t index = 0;  // the element being read (arrays)
  };
  std::vector<Frame> frames;

  // The JSON pointer of the value being read; up_to_first_array: stop at the first array.
  std::string pointer(bool up_to_first_array) const {
    std::string p;
    for (auto& f : frames) {
      if (f.object && f.key.empty()) break;
      if (!f.object && up_to_first_array) break;
      p += "/" + (f.object ? pointer_token(f.key) : std::to_string(f.index));
    }
    return p;
  }
  void value_done() {
    if (!frames.empty() && !frames.back().object) ++frames.back().index;
  }
};

// Parser callback that rejects deeper nesting, naming the object members on the path (up to the
// first array) as the JSON pointer, and keeps the position for other errors.
class DepthLimit {
 public:
  DepthLimit(const std::string& file, ParsePosition* at) : m_file(file), m_at(at) {}
  bool operator()(int, Json::parse_event_t event, Json& parsed) {
    using E = Json::parse_event_t;
    auto& frames = m_at->frames;
    if (event == E::object_start || event == E::array_start) {
      frames.push_back({event == E::object_start, "", 0});
      if (frames.size() > max_json_depth)
        throw InputError(m_file, m_at->pointer(true), "expected at most " + std::to_string(max_json_depth) +
                                                          " levels of nesting, got a value nested deeper");
    } else if (event == E::object_end || event == E::array_end) {
      if (!frames.empty()) frames.pop_back();
      m_at->value_done();
    } else if (event == E::key && !frames.empty()) {
      frames.back().key = parsed.get<std::string>();
    } else if (event == E::value) {
      m_at->value_done();
    }
    return true;
  }

 private:
  const std::string& m_file;
  ParsePosition* m_at;
};

}  // namespace

std::string describe(const Json& j) {
  // Never dump a structure (it may be nested deeper than the stack allows).
  if (j.is_array()) return "an array of " + std::to_string(j.size());
  if (j.is_object()) return "an object of " + std::to_string(j.size()) + " keys";
  std::string s = j.dump();
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

std::string pointer_token(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

Json parse_json_text(const std::string& text, const std::string& file) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw InputError(file, "", "file is empty, expected a JSON object");
  ParsePosition at;
  try {
    return Json::parse(text, DepthLimit(file, &at));
  } catch (const Json::out_of_range& e) {
    // A number beyond the range of a double (1e400): named by where it is.
    std::string what = e.what();
    const auto quote = what.find('\'');
    const std::string number = quote == std::string::npos ? "" : what.substr(quote);
    throw InputError(file, at.pointer(false), "expected a finite number, got " + (number.empty() ? std::string("one") : number) +
                                                  " (beyond the range of a double)");
  } catch (const Json::parse_error& e) {
    // Byte offset to line and column.
    size_t pos = std::min(e.byte == 0 ? size_t(0) : size_t(e.byte - 1), text.size());
    size_t line = 1, col = 1;
    for (size_t k = 0; k < pos; ++k) {
      if (text[k] == '\n') ++line, col = 1;
      else ++col;
    }
    std::string what = e.what();
    auto p = what.find("parse error");
    auto colon = what.find(": ", p == std::string::npos ? 0 : p);
    std::string detail = colon == std::string::npos ? what : what.substr(colon + 2);
    throw InputError(file, "", "invalid JSON at line " + std::to_string(line) + ", column " +
                                   std::to_string(col) + ": " + detail);
  }
}

Json load_json_file(const std::string& path) {
  // Every sphbench file is far smaller; a device such as /dev/zero would never end.
  constexpr size_t max_bytes = size_t(256) << 20;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw InputError(path, "", std::string("cannot open file: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path, "", "is a directory, expected a JSON file");
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, "", std::string("cannot read file: ") + std::strerror(errno));
  std::string text;
  char buf[65536];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      throw InputError(path, "", std::string("cannot read file: ") + std::strerror(err));
    }
    if (n == 0) break;
    if (text.size() + size_t(n) > max_bytes) {
      ::close(fd);
      throw InputError(path, "", "expected a JSON file of at most " + std::to_string(max_bytes >> 20) + " MiB, got more");
    }
    text.append(buf, size_t(n));
  }
  ::close(fd);
  return parse_json_text(text, path);
}

JsonReader::JsonReader(const Json& root, std::string file) : m_root(&root), m_file(std::move(file)) {}

JsonReader::Object JsonReader::root() const {
  if (!m_root->is_object()) throw InputError(m_file, "", "expected a JSON object at the top level, got " + type_name(*m_root));
  return Object(this, m_root, "");
}

void JsonReader::check_unused(const Json& j, const std::string& pointer) const {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string p = pointer + "/" + pointer_token(it.key());
      if (!m_used->count(p)) throw InputError(m_file, p, "unknown key '" + it.key() + "'");
      if (!m_used->count(p + "#all")) check_unused(it.value(), p);
    }
  } else if (j.is_array()) {
    for (size_t k = 0; k < j.size(); ++k)
      if (j[k].is_object()) check_unused(j[k], pointer + "/" + std::to_string(k));
  }
}

void JsonReader::finish() const { check_unused(*m_root, ""); }

void JsonReader::Object::fail(const std::string& key, const std::string& expected) const {
  throw InputError(file(), key.empty() ? m_pointer : pointer(key), expected);
}

bool JsonReader::Object::has(const std::string& key) const { return m_json->contains(key); }

const Json& JsonReader::Object::raw(const std::string& key) const {
  if (!has(key)) fail(key, "missing required key '" + key + "'");
  m_reader->mark(pointer(key));
  return m_json->at(key);
}

void JsonReader::Object::consume(const std::string& key) const {
  if (!has(key)) return;
  m_reader->mark(pointer(key));
  m_reader->mark(pointer(key) + "#all");
}

std::vector<std::string> JsonReader::Object::keys() const {
  std::vector<std::string> k;
  for (auto it = m_json->begin(); it != m_json->end(); ++it) k.push_back(it.key());
  return k;
}

JsonReader::Object JsonReader::Object::object(const std::string& key) const {
  const Json& j = raw(key);
  if (!j.is_object()) fail(key, "expected an object, got " + type_name(j));
  return Object(m_reader, &j, pointer(key));
}

std::optional<JsonReader::Object> JsonReader::Object::optional_object(const std::string& key) const {
  if (!has(key)) return std::nullopt;
  return object(key);
}

std::vector<JsonReader::Object> JsonReader::Object::object_array(const std::string& key, bool allow_empty) const {
  const Json& j = raw(key);
  if (!j.is_array()) fail(key, "expected an array of objects, got " + type_name(j));
  if (j.empty() && !allow_empty) fail(key, "expected a non-empty array of objects, got []");
  std::vector<Object> out;
  for (size_t k = 0; k < j.size(); ++k) {
    const std::string p = pointer(key) + "/" + std::to_string(k);
    if (!j[k].is_object()) throw InputError(file(), p, "expected an object, got " + type_name(j[k]));
    out.push_back(Object(m_reader, &j[k], p));
  }
  return out;
}

std::string JsonReader::Object::string(const std::string& key) const {
  const Json& j = raw(key);
  if (!j.is_string()) fail(key, "expected a string, got " + type_name(j));
  return j.get<std::string>();
}

std::string JsonReader::Object::string_or(const std::string& key, const std::string& def) const {
  return has(key) ? string(key) : def;
}

std::string JsonReader::Object::enumeration(const std::string& key, const std::vector<std::string>& choices,
                                            const std::string* def) const {
  std::string list;
  for (auto& c : choices) list += (list.empty() ? "" : " | ") + ("\"" + c + "\"");
  if (!has(key)) {
    if (def) return *def;
    fail(key, "missing required key '" + key + "' (one of " + list + ")");
  }
  const Json& j = raw(key);
  if (!j.is_string()) fail(key, "expected one of " + list + ", got " + type_name(j));
  const std::string v = j.get<std::string>();
  for (auto& c : choices)
    if (c == v) return v;
  fail(key, "expected one of " + list + ", got \"" + v + "\"");
}

static std::string range_text(double lo, double hi, bool lo_open) {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && lo == 0 && lo_open && !has_hi) return "a positive finite number";
  if (has_lo && lo == 0 && !lo_open && !has_hi) return "a finite number >= 0";
  if (!has_lo && !has_hi) return "a finite number";
  std::string s = "a finite number";
  if (has_lo) s += std::string(lo_open ? " > " : " >= ") + fmt_num(lo);
  if (has_lo && has_hi) s += " and";
  if (has_hi) s += " <= " + fmt_num(hi);
  return s;
}

static bool json_number(const Json& j, double& v) {
  if (!j.is_number()) return false;
  v = j.get<double>();
  return true;
}

double JsonReader::Object::number(const std::string& key, double lo, double hi, bool lo_open) const {
  const Json& j = raw(key);
  double v;
  const std::string want = range_text(lo, hi, lo_open);
  // JSON has no NaN or infinity; strings "nan"/"inf" and out-of-range values land here.
  if (!json_number(j, v)) fail(key, "expected " + want + ", got " + describe(j));
  if (!std::isfinite(v) || v < lo || v > hi || (lo_open && v == lo)) fail(key, "expected " + want + ", got " + describe(j));
  return v;
}

double JsonReader::Object::number_or(const std::string& key, double def, double lo, double hi, bool lo_open) const {
  return has(key) ? number(key, lo, hi, lo_open) : def;
}

long long JsonReader::Object::integer(const std::string& key, long long lo, long long hi) const {
  const Json& j = raw(key);
  const std::string want = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  double v;
  if (!json_number(j, v) || !std::isfinite(v) || std::floor(v) != v) fail(key, "expected " + want + ", got " + describe(j));
  if (v < double(lo) || v > double(hi)) fail(key, "expected " + want + ", got " + describe(j));
  return (long long)v;
}

long long JsonReader::Object::integer_or(const std::string& key, long long def, long long lo, long long hi) const {
  return has(key) ? integer(key, lo, hi) : def;
}

std::vector<double> JsonReader::Object::vector(const std::string& key, int length) const {
  const Json& j = raw(key);
  const std::string want = length > 0 ? "an array of " + std::to_string(length) + " finite numbers"
                                      : "a non-empty array of finite numbers";
  if (!j.is_array()) fail(key, "expected " + want + ", got " + describe(j));
  if ((length > 0 && int(j.size()) != length) || j.empty())
    fail(key, "expected " + want + " (the scenario's dimension), got " + std::to_string(j.size()) + " values");
  std::vector<double> out;
  for (auto& e : j) {
    double v;
    if (!json_number(e, v) || !std::isfinite(v)) fail(key, "expected " + want + ", got " + describe(j));
    out.push_back(v);
  }
  return out;
}

std::vector<double> JsonReader::Object::number_array(const std::string& key, double lo, double hi) const {
  const Json& j = raw(key);
  const std::string want = "an array of numbers, each " + range_text(lo, hi, false);
  if (!j.is_array()) fail(key, "expected " + want + ", got " + describe(j));
  std::vector<double> out;
  for (auto& e : j) {
    double v;
    if (!json_number(e, v) || !std::isfinite(v) || v < lo || v > hi) fail(key, "expected " + want + ", got " + describe(j));
    out.push_back(v);
  }
  return out;
}

}  // namespace sph
