#include "enclose/jobs/report_page.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "enclose/jobs/output_files.hpp"

namespace fs = std::filesystem;

namespace enclose::jobs {

namespace {

constexpr std::uintmax_t kMaxEmbeddedVideo = 64ull << 20;
constexpr std::size_t kMaxTableRows = 500;

std::string escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string base64(const std::string& bytes) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += digits[(v >> 18) & 63];
    out += digits[(v >> 12) & 63];
    out += digits[(v >> 6) & 63];
    out += digits[v & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += digits[(v >> 18) & 63];
    out += digits[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? digits[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

void csv_table(std::ostringstream& html, const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::size_t rows = 0, shown = 0;
  html << "<table class=\"data\">\n";
  bool header = true;
  while (std::getline(in, line)) {
    if (!header) ++rows;
    if (!header && shown >= kMaxTableRows) continue;
    html << "<tr>";
    std::stringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ','))
      html << (header ? "<th>" : "<td>") << escape(cell) << (header ? "</th>" : "</td>");
    html << "</tr>\n";
    if (!header) ++shown;
    header = false;
  }
  html << "</table>\n<p class=\"note\">" << rows << " rows"
       << (rows > shown ? ", the first " + std::to_string(shown) + " shown" : "") << " ("
       << escape(file.filename().string()) << ")</p>\n";
}

// Sets data-status on <body> once every figure and the video have loaded or failed, and
// collects script errors: what a reader sees at the top, and what the browser test reads.
const char* kLoadCheck = R"(<script>
(function () {
  var errors = [];
  window.addEventListener('error', function (e) { errors.push(String(e.message || e.type)); }, true);
  function done() {
    var imgs = Array.prototype.slice.call(document.querySelectorAll('img.figure'));
    var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); }).map(function (i) { return i.alt; });
    var v = document.querySelector('video');
    var video = !v ? 'none' : (v.readyState >= 1 && v.videoWidth > 0 ? v.videoWidth + 'x' + v.videoHeight : 'failed');
    if (video === 'failed') bad.push('video');
    var ok = bad.length === 0 && errors.length === 0;
    var s = document.getElementById('load-status');
    document.body.setAttribute('data-status', ok ? 'ok' : 'failed');
    s.textContent = (ok ? 'loaded: ' : 'NOT loaded: ' + bad.concat(errors).join(', ') + '; ') + imgs.length +
                    ' figures, video ' + video;
  }
  window.addEventListener('load', function () {
    var v = document.querySelector('video');
    if (!v || v.readyState >= 1) { done(); return; }
    v.addEventListener('loadedmetadata', done);
    v.addEventListener('error', done);
    setTimeout(done, 8000);
  });
})();
</script>
)";

// The page's own definition, kept in it so that `enclose plot` can draw it again around
// new figures without the command that wrote it.
constexpr const char* kSpecOpen = "<script type=\"application/json\" id=\"enclose-report-page\">";
constexpr const char* kSpecClose = "</script>";

nlohmann::json spec_json(const ReportPage& page) {
  nlohmann::json rows = nlohmann::json::array();
  for (const ReportRow& r : page.rows)
    rows.push_back({{"what", r.what},
                    {"value", r.value},
                    {"band", r.band},
                    {"pass", r.pass ? nlohmann::json(*r.pass) : nlohmann::json()}});
  nlohmann::json texts = nlohmann::json::array();
  for (const auto& [heading, file] : page.texts) texts.push_back({heading, file});
  return {{"title", page.title},
          {"subtitle", page.subtitle},
          {"rows", rows},
          {"figures", page.figures},
          {"video", page.video},
          {"table_csv", page.table_csv},
          {"table_title", page.table_title},
          {"texts", texts}};
}

ReportPage spec_from_json(const nlohmann::json& j) {
  ReportPage page;
  page.title = j.at("title").get<std::string>();
  page.subtitle = j.at("subtitle").get<std::string>();
  for (const nlohmann::json& r : j.at("rows"))
    page.rows.push_back({r.at("what").get<std::string>(), r.at("value").get<std::string>(),
                         r.at("band").get<std::string>(),
                         r.at("pass").is_null() ? std::nullopt : std::optional<bool>(r.at("pass").get<bool>())});
  page.figures = j.at("figures").get<std::vector<std::string>>();
  page.video = j.at("video").get<std::string>();
  page.table_csv = j.at("table_csv").get<std::string>();
  page.table_title = j.at("table_title").get<std::string>();
  for (const nlohmann::json& t : j.at("texts"))
    page.texts.emplace_back(t.at(0).get<std::string>(), t.at(1).get<std::string>());
  return page;
}

}  // namespace

std::string figure_text(double value, const std::string& unit) {
  if (!std::isfinite(value)) return std::isnan(value) ? "n/a" : (value > 0 ? "inf" : "-inf");
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.4g", value);
  return unit.empty() ? std::string(buf) : std::string(buf) + " " + unit;
}

void write_report_page(const fs::path& dir, const ReportPage& page) {
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" << escape(page.title)
       << "</title>\n<style>\n"
          "body{font-family:sans-serif;margin:2em auto;max-width:1100px;color:#222}\n"
          "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:2px 8px;text-align:left}\n"
          "table.data{font-size:12px}td.pass{background:#d6f5d6}td.fail{background:#f8d0d0;font-weight:bold}\n"
          "img.figure{max-width:100%;border:1px solid #eee;margin:0.5em 0}video{max-width:100%}\n"
          "pre{background:#f6f6f6;padding:0.5em;overflow-x:auto;font-size:12px}.note{color:#666;font-size:12px}\n"
          "#load-status{color:#666;font-size:12px}\n</style>\n"
       << kLoadCheck << "</head>\n<body data-status=\"loading\">\n";
  html << "<h1>" << escape(page.title) << "</h1>\n<p>" << escape(page.subtitle) << "</p>\n";
  html << "<p id=\"load-status\">loading figures and video...</p>\n";
  if (!page.rows.empty()) {
    html << "<h2>Summary</h2>\n<table><tr><th>figure</th><th>value</th><th>band</th><th>result</th></tr>\n";
    for (const ReportRow& r : page.rows) {
      const std::string result = !r.pass ? "" : (*r.pass ? "pass" : "FAIL");
      html << "<tr><td>" << escape(r.what) << "</td><td>" << escape(r.value) << "</td><td>" << escape(r.band)
           << "</td><td class=\"" << (!r.pass ? "" : (*r.pass ? "pass" : "fail")) << "\">" << result << "</td></tr>\n";
    }
    html << "</table>\n";
  }
  bool any_figure = false;
  for (const std::string& f : page.figures) {
    if (!fs::exists(dir / f)) continue;
    if (!any_figure) html << "<h2>Figures</h2>\n";
    any_figure = true;
    html << "<img class=\"figure\" alt=\"" << escape(f) << "\" src=\"data:image/png;base64,"
         << base64(read_text_file(dir / f)) << "\">\n";
  }
  if (!any_figure && !page.figures.empty())
    html << "<h2>Figures</h2>\n<p class=\"note\">none drawn (enclose plot " << escape(dir.string())
         << " draws them where matplotlib is installed)</p>\n";
  if (!page.video.empty() && fs::exists(dir / page.video)) {
    html << "<h2>Video</h2>\n";
    std::error_code ec;
    if (fs::file_size(dir / page.video, ec) <= kMaxEmbeddedVideo)
      html << "<video controls muted preload=\"metadata\" src=\"data:video/mp4;base64,"
           << base64(read_text_file(dir / page.video)) << "\"></video>\n";
    else
      html << "<video controls muted preload=\"metadata\" src=\"" << escape(page.video) << "\"></video>\n"
           << "<p class=\"note\">linked, not embedded (over 64 MiB): keep " << escape(page.video)
           << " beside this page</p>\n";
  }
  if (!page.table_csv.empty() && fs::exists(dir / page.table_csv)) {
    html << "<h2>" << escape(page.table_title) << "</h2>\n";
    csv_table(html, dir / page.table_csv);
  }
  for (const auto& [heading, file] : page.texts) {
    if (!fs::exists(dir / file)) continue;
    html << "<h2>" << escape(heading) << "</h2>\n<pre>" << escape(read_text_file(dir / file)) << "</pre>\n";
  }
  // JSON inside <script>: "</" would end the element, so it is written "<\/" (JSON reads it back as "</").
  std::string spec = spec_json(page).dump();
  for (std::size_t at = 0; (at = spec.find("</", at)) != std::string::npos; at += 3) spec.replace(at, 2, "<\\/");
  html << kSpecOpen << spec << kSpecClose << "\n</body></html>\n";
  write_text(dir / "report.html", html.str());
}

bool rebuild_report_page(const fs::path& dir) {
  const fs::path file = dir / "report.html";
  if (!fs::exists(file)) return false;
  const std::string html = read_text_file(file);
  const std::size_t open = html.rfind(kSpecOpen);
  const std::size_t begin = open == std::string::npos ? open : open + std::string(kSpecOpen).size();
  const std::size_t end = open == std::string::npos ? open : html.find(kSpecClose, begin);
  if (end == std::string::npos)
    throw std::invalid_argument(file.string() + ": no page definition in it (written by an older enclose?)");
  try {
    write_report_page(dir, spec_from_json(nlohmann::json::parse(html.substr(begin, end - begin))));
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(file.string() + ": its page definition does not read (" + e.what() + ")");
  }
  return true;
}

}  // namespace enclose::jobs
