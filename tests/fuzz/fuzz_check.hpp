#pragma once
// What every parser promises about bad input, checked on each fuzz input: it either
// parses, or throws an exception whose message is one line that starts with the name
// it was given for the input (so the user learns which file). Anything else, a crash,
// a sanitizer report, another exception type escaping, aborts the run, which libFuzzer
// records as a finding.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

namespace enclose::fuzz {

[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "fuzz finding: %s\n", what.c_str());
  std::abort();
}

/// Runs `parse`; an exception must carry a one-line message naming `name`.
template <typename Parse>
void expect_parsed_or_named_error(const char* name, Parse&& parse) {
  try {
    parse();
  } catch (const std::exception& e) {
    const std::string m = e.what();
    if (m.find('\n') != std::string::npos) finding("a message of several lines: " + m);
    if (m.rfind(name, 0) != 0) finding("a message that does not start with '" + std::string(name) + "': " + m);
  }
}

}  // namespace enclose::fuzz
