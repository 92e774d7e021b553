#pragma once
// What every parser promises about bad input, checked on each fuzz input: it either
// parses, or throws an exception whose message is one line that starts with the name
// it was given for the input (so the user learns which file). Anything else, a crash,
// a sanitizer report, another exception type escaping, aborts the run, which libFuzzer
// records as a finding.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <string>
#include <utility>

namespace enclose::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "fuzz finding: %s\n", what.c_str());
  std::abort();
}

/// Runs `parse`; an exception must carry a one-line message starting with one of `names`
/// (the input's file, or the option it came through).
template <typename Parse>
void expect_parsed_or_named_error(std::initializer_list<std::string> names, Parse&& parse) {
  try {
    parse();
  } catch (const std::exception& e) {
    const std::string m = e.what();
    if (m.find('\n') != std::string::npos) finding("a message of several lines: " + m);
    bool named = false;
    for (const std::string& n : names) named |= m.rfind(n, 0) == 0;
    if (!named) finding("a message that does not start with '" + *names.begin() + "': " + m);
  }
}

/// Runs `parse`; an exception must carry a one-line message naming `name`.
template <typename Parse>
void expect_parsed_or_named_error(const char* name, Parse&& parse) {
  expect_parsed_or_named_error({std::string(name)}, std::forward<Parse>(parse));
}

/// Writes the fuzz input to `path` (the readers under test read files).
inline void write_input(const std::string& path, const std::uint8_t* data, std::size_t size) {
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), size);
}

}  // namespace enclose::fuzz
