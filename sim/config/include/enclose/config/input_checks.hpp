#pragma once
/// @file
/// The checks every reader of outside input shares, so that a bad file gets the same
/// one-line message from each: numbers parsed whole, text that must be UTF-8, YAML
/// documents with duplicate keys, and excerpts of values that stay short even when a
/// YAML alias would expand them without bound.

#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace enclose::config {

/// The whole of `text` (blanks around it allowed) as a finite double; nullopt for
/// anything else ("0.1junk", "", "nan", "1e999").
std::optional<double> parse_finite_number(std::string_view text);

/// The byte offset of the first byte sequence in `text` that is not UTF-8 (overlong
/// forms, surrogates and code points above U+10FFFF included), or nullopt.
std::optional<std::size_t> invalid_utf8_offset(std::string_view text);

/// The 1-based line holding byte `offset` of `text`.
int line_at(std::string_view text, std::size_t offset);

/// `text` with control characters written as \xNN, so a library's message that quotes
/// the input (a newline, a NUL) still fits on one line.
std::string printable(std::string_view text);

/// A one-line excerpt of a YAML value for messages, at most about `max_chars` long: a
/// scalar quoted, a collection in flow style cut with "...". Walks only what it prints,
/// so an alias bomb costs nothing.
std::string yaml_excerpt(const YAML::Node& node, std::size_t max_chars = 60);

/// A key written twice in one mapping.
struct DuplicateKey {
  std::string path;  ///< "camera.width" (the repeated key last)
  int line = 0;      ///< 1-based line of the second occurrence
};

/// The first duplicate key anywhere in the document (yaml-cpp keeps both and reads the
/// first). Each aliased collection is visited once, so the walk is linear in the text.
std::optional<DuplicateKey> find_duplicate_key(const YAML::Node& root);

}  // namespace enclose::config
