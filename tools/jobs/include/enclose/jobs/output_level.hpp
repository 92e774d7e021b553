#pragma once
/// @file
/// How much a job says: -q (warnings and errors only), normal, or -v (also what it reads,
/// writes and runs, on stderr). One level per process, set by the CLI's flags.
#include <string>

namespace enclose::jobs {

enum class OutputLevel { quiet, normal, verbose };
OutputLevel& output_level();
inline bool quiet() { return output_level() == OutputLevel::quiet; }
/// With -v: "enclose: MESSAGE" on stderr.
void verbose_note(const std::string& message);

}  // namespace enclose::jobs
