// report.html opened in a real browser (Debian's chromium, headless): it renders with no
// console message, and its figures and its video load (the page's own check, which sets
// <body data-status> once every image and the video have loaded or failed).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "cli_runner.hpp"

namespace {

namespace fs = std::filesystem;

struct Page {
  std::string status;   ///< data-status of <body> after load: ok, failed, loading
  std::string line;     ///< the page's load-status line
  std::string console;  ///< every console message chromium logged
};

Page open_in_chromium(const fs::path& html) {
  const fs::path dom = html.parent_path() / ".dom", log = html.parent_path() / ".chromium.log";
  const std::string cmd =
      "timeout 120 chromium --headless --no-sandbox --disable-gpu --virtual-time-budget=20000 "
      "--enable-logging=stderr --v=0 --dump-dom 'file://" +
      html.string() + "' >'" + dom.string() + "' 2>'" + log.string() + "'";
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 0) << enclose::testing::read_text(log);
  const std::string text = enclose::testing::read_text(dom);
  Page p;
  std::smatch m;
  if (std::regex_search(text, m, std::regex("<body[^>]*data-status=\"([a-z]+)\""))) p.status = m[1];
  if (std::regex_search(text, m, std::regex("id=\"load-status\">([^<]*)<"))) p.line = m[1];
  std::ifstream in(log);
  for (std::string l; std::getline(in, l);)
    if (l.find(":CONSOLE") != std::string::npos) p.console += l + "\n";
  return p;
}

bool have_chromium() { return std::system("command -v chromium >/dev/null 2>&1") == 0; }

TEST(ReportPage, AVisionRunsPageLoadsItsFiguresAndVideoInChromium) {
  ASSERT_TRUE(have_chromium()) << "chromium is not installed (bash tools/setup.sh installs it)";
  const fs::path out = enclose::testing::fresh_temp_dir("report_vision");
  const std::string s = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_matlab_vision.yaml";
  const auto r = enclose::testing::run_cli("run " + s + " --duration 2 -q --out '" + out.string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(out / "report.html"));
  const std::string html = enclose::testing::read_text(out / "report.html");
  // Self-contained: figures and video are data, nothing refers to another file.
  EXPECT_EQ(html.find("src=\"errors.png\""), std::string::npos);
  EXPECT_NE(html.find("data:video/mp4;base64,"), std::string::npos);
  EXPECT_NE(html.find("safety bounds (7), (11)"), std::string::npos);
  EXPECT_NE(html.find("Resolved config (config.yaml)"), std::string::npos);
  const Page p = open_in_chromium(out / "report.html");
  EXPECT_EQ(p.status, "ok") << p.line;
  EXPECT_NE(p.line.find("loaded: 3 figures, video 1440x480"), std::string::npos) << p.line;
  EXPECT_EQ(p.console, "");
}

TEST(ReportPage, ReplayAndEdgeBenchPagesLoadInChromium) {
  ASSERT_TRUE(have_chromium()) << "chromium is not installed (bash tools/setup.sh installs it)";
  const std::string src = ENCLOSE_SOURCE_DIR;
  const fs::path replay = enclose::testing::fresh_temp_dir("report_replay");
  auto r = enclose::testing::run_cli("replay " + src + "/datasets/footage/sample/clip.mp4 --calib " + src +
                                     "/datasets/footage/sample/camera.yaml --telemetry " + src +
                                     "/datasets/footage/sample/telemetry.csv -q --out '" + replay.string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  Page p = open_in_chromium(replay / "report.html");
  EXPECT_EQ(p.status, "ok") << p.line;
  EXPECT_NE(p.line.find("loaded: 1 figures, video 640x480"), std::string::npos) << p.line;
  EXPECT_EQ(p.console, "");
  const fs::path bench = enclose::testing::fresh_temp_dir("report_bench");
  r = enclose::testing::run_cli("edge-bench " + src + "/datasets/image_sets/edges_small -q --out '" + bench.string() +
                                "'");
  ASSERT_EQ(r.code, 0) << r.err;
  p = open_in_chromium(bench / "report.html");
  EXPECT_EQ(p.status, "ok") << p.line;
  EXPECT_NE(p.line.find("loaded: 2 figures, video none"), std::string::npos) << p.line;
  EXPECT_EQ(p.console, "");
  EXPECT_NE(enclose::testing::read_text(bench / "report.html").find("area: tangent-line error, bias / RMS"),
            std::string::npos);
}

TEST(ReportPage, TheCheckSeesABrokenFigure) {
  ASSERT_TRUE(have_chromium()) << "chromium is not installed (bash tools/setup.sh installs it)";
  const fs::path out = enclose::testing::fresh_temp_dir("report_broken");
  const std::string s = std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/paper_matlab.yaml";
  // An ideal run's page (figures, no video) ...
  auto r = enclose::testing::run_cli("run " + s + " --duration 2 -q --out '" + out.string() + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  // ... and a figure that is not a PNG is reported as not loaded.
  const std::string html = enclose::testing::read_text(out / "report.html");
  const std::size_t at = html.find("data:image/png;base64,");
  ASSERT_NE(at, std::string::npos);
  std::string broken = html;
  broken.replace(at + 22, 16, "AAAAAAAAAAAAAAAA");
  std::ofstream(out / "broken.html") << broken;
  const Page p = open_in_chromium(out / "broken.html");
  EXPECT_EQ(p.status, "failed");
  EXPECT_NE(p.line.find("NOT loaded: errors.png"), std::string::npos) << p.line;
}

}  // namespace
