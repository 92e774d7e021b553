#pragma once
// report.html: one self-contained page beside a command's outputs (figures and video
// embedded), a summary table with pass/fail against the scenario's bands, the events and
// the resolved config. It carries a small script that reports, in the page itself,
// whether every figure and the video loaded (what the browser test reads).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace enclose::jobs {

struct ReportRow {
  std::string what;          ///< "tail |e_beta|, last 10 s"
  std::string value;         ///< with its unit
  std::string band;          ///< what it is held to ("<= 0.005 rad"), "" for a plain figure
  std::optional<bool> pass;  ///< nullopt: no band
};

struct ReportPage {
  std::string title;
  std::string subtitle;
  std::vector<ReportRow> rows;
  std::vector<std::string> figures;  ///< PNG files in the folder (missing ones are skipped)
  std::string video;                 ///< an MP4 in the folder, "" for none
  std::string table_csv;             ///< a CSV in the folder shown as a table (events.csv), "" for none
  std::string table_title;
  /// (heading, text file in the folder) shown as preformatted text: config.yaml, report.md.
  std::vector<std::pair<std::string, std::string>> texts;
};

/// Writes dir/report.html (atomically). Videos over 64 MiB are linked, not embedded.
void write_report_page(const std::filesystem::path& dir, const ReportPage& page);

/// Writes dir/report.html again from the definition its last write kept in it, around the
/// folder's figures as they are now (after `enclose plot`). False when there is no
/// report.html; std::invalid_argument naming the file when it holds no readable definition.
bool rebuild_report_page(const std::filesystem::path& dir);

/// A number with its unit, 4 significant digits ("0.01873 rad").
std::string figure_text(double value, const std::string& unit);

}  // namespace enclose::jobs
