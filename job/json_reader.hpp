#pragma once
// Strict reading of JSON values with errors that name the JSON path, the expectation and what was
// found. Used by the job document and by the HTTP service for its own request bodies.
#include <nlohmann/json.hpp>
#include <cstddef>
#include <initializer_list>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "plant/frame.hpp"

namespace cdpr {

/// `text` with every byte that is not part of a well-formed UTF-8 sequence, and every ASCII control
/// character (a newline in a key, say), written as "\xNN": what a message quotes of untrusted input
/// (a key, a parser's "last read", a cut string) stays one printable line and serialisable
/// (nlohmann's dump() throws on invalid UTF-8).
std::string printable_utf8(std::string_view text);

/// A caller's mistake in a document: `path` is the JSON path ("plant.anchors[2]"), what() the
/// one-line message "<path>: expected …, found …".
/// Both are made printable UTF-8 (printable_utf8): one line, always printable and serialisable.
class JobError : public std::runtime_error {
 public:
  JobError(std::string path, const std::string& message)
      : std::runtime_error(printable_utf8((path.empty() ? std::string("document") : path) + ": " + message)),
        path_(printable_utf8(path)) {}
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// Deepest nesting of arrays and objects parse_json_strict accepts. The job document needs 4
/// (scenarios[].disturbance.amplitude); a limit keeps every later recursive walk of the value
/// (dump, comparison, copies) far from the stack's end, whatever the input.
inline constexpr std::size_t kMaxJsonDepth = 64;

/// Parses JSON text, rejecting malformed JSON, duplicate keys (which would silently drop a value)
/// and nesting deeper than kMaxJsonDepth.
nlohmann::json parse_json_strict(std::string_view text);

/// A short rendering of a JSON value for messages ("[1,2]", "\"cable\"", "null"): at most 60
/// bytes, cut at a character boundary, and computed without recursing through the value (so any
/// value, however deep, is safe to describe).
std::string describe(const nlohmann::json& value);

std::string join_path(const std::string& parent, std::string_view key);
std::string index_path(const std::string& parent, std::size_t index);

[[noreturn]] void fail(const std::string& path, const std::string& expected, const nlohmann::json& found);

/// `one of "a", "b", "c"` for a message's expectation: the names `name(x)` of every x of `items`.
template <class Range, class Name>
std::string one_of(const Range& items, Name name) {
  std::string out;
  for (const auto& x : items) out += (out.empty() ? "one of \"" : ", \"") + std::string(name(x)) + "\"";
  return out;
}
/// The same for a list of (name, value) pairs.
template <class Range>
std::string one_of(const Range& pairs) {
  return one_of(pairs, [](const auto& p) { return p.first; });
}

/// Reads the fields of one JSON object; finish() rejects any field that was not asked for.
class ObjectReader {
 public:
  ObjectReader(const nlohmann::json& value, std::string path);

  /// The field, or nullptr when absent ("use the default"). A null is an error naming the field: it
  /// would otherwise be a silent default (`{"optimizer": null}` ran the default optimizer).
  const nlohmann::json* get(std::string_view key);
  /// The field, or nullptr when absent or null: for the fields where null means "none"
  /// (job-document.md: disturbance, max_evaluations, target_cost, max_seconds).
  const nlohmann::json* get_nullable(std::string_view key);
  bool has(std::string_view key) const;
  bool has_null(std::string_view key) const;
  std::string path(std::string_view key) const { return join_path(path_, key); }
  const std::string& path() const { return path_; }
  void finish() const;

  double number(std::string_view key, double fallback);
  double positive(std::string_view key, double fallback);
  double non_negative(std::string_view key, double fallback);
  int integer(std::string_view key, int fallback, int min, int max);
  Vec3 vec3(std::string_view key, const Vec3& fallback);
  std::string string(std::string_view key, const std::string& fallback);

  /// One of `names` (index into `names`), else an error listing them.
  template <class Enum>
  Enum choice(std::string_view key, Enum fallback, std::initializer_list<std::pair<const char*, Enum>> names) {
    return choice_of(key, fallback, names);
  }
  /// The same with any range of (name, value) pairs (a table such as kMetricNames).
  template <class Enum, class Range>
  Enum choice_of(std::string_view key, Enum fallback, const Range& names);

 private:
  const nlohmann::json& value_;
  std::string path_;
  std::vector<std::string> known_;
};

double read_number(const nlohmann::json& value, const std::string& path);
Vec3 read_vec3(const nlohmann::json& value, const std::string& path);
/// [x, y, z]: how every output writes a 3-vector.
inline nlohmann::json vec3_json(const Vec3& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }
std::vector<double> read_numbers(const nlohmann::json& value, const std::string& path, std::size_t min_size,
                                 std::size_t max_size);

template <class Enum, class Range>
Enum ObjectReader::choice_of(std::string_view key, Enum fallback, const Range& names) {
  const nlohmann::json* v = get(key);
  if (!v) return fallback;
  for (const auto& [name, e] : names)
    if (v->is_string() && v->get_ref<const std::string&>() == name) return e;
  fail(path(key), one_of(names), *v);
}

}  // namespace cdpr
