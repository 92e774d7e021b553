// enclose: vision-in-the-loop multirobot target enclosing.
#include <opencv2/core.hpp>
#include <cstdlib>
#include <iostream>

#include "commands.hpp"
#include "enclose/io/mcap.hpp"
#include "output_files.hpp"
#include "render_process.hpp"
#include "enclose/perception/tags.hpp"
#include "enclose/sim/simulator.hpp"

namespace {

/// One line, whatever a library put in its message.
std::string one_line(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  return text;
}

/// A first word that is neither an option nor a subcommand is refused here, naming the
/// subcommands: CLI11 would report only that a subcommand is required.
bool first_word_is_a_subcommand(CLI::App& app, int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') return true;
  std::string known;
  bool found = false;
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
    found = found || sub->get_name() == argv[1];
    known += (known.empty() ? "" : ", ") + sub->get_name();
  }
  if (!found)
    std::cerr << "enclose: error: '" << argv[1] << "' is not a subcommand (one of: " << known << "; see --help)\n";
  return found;
}

}  // namespace

int main(int argc, char** argv) {
  // The render processes (tools/render_process.hpp): this executable again, not commands.
  if (argc == 2 && std::string(argv[1]) == "__render-tiles") return enclose::tools::serve_tiles();
  if (argc == 2 && std::string(argv[1]) == "__render-frames") return enclose::tools::serve_frames();
  // FFmpeg and OpenCV print their own diagnostics to stderr when a video does not open;
  // enclose reports the failure in its own one line. A user's own setting wins.
  setenv("OPENCV_FFMPEG_LOGLEVEL", "-8", 0);  // AV_LOG_QUIET
  setenv("OPENCV_LOG_LEVEL", "ERROR", 0);
  enclose::perception::keep_detector_memory();
  CLI::App app{"enclose: adaptive angle-constrained multirobot target enclosing (Lu, Dai, Jin)"};
  app.require_subcommand(1);
  // Every option's default in --help ([default]), whatever the command.
  app.option_defaults()->always_capture_default();
  app.set_version_flag("--version",
                       std::string("enclose ") + ENCLOSE_VERSION + " (data: " + enclose::tools::data_dir() + ")");
  const enclose::tools::Command run = enclose::tools::add_run_command(app);
  const enclose::tools::Command render = enclose::tools::add_render_command(app);
  const enclose::tools::Command dataset = enclose::tools::add_dataset_command(app);
  const enclose::tools::Command edge_bench = enclose::tools::add_edge_bench_command(app);
  const enclose::tools::Command footage = enclose::tools::add_footage_command(app);
  const enclose::tools::Command replay = enclose::tools::add_replay_command(app);
  const enclose::tools::Command bag = enclose::tools::add_bag_command(app);
  const enclose::tools::Command sweep = enclose::tools::add_sweep_command(app);
  const enclose::tools::Command budget = enclose::tools::add_budget_command(app);
  const enclose::tools::Command plot = enclose::tools::add_plot_command(app);
  enclose::tools::add_output_level_flags(app);
  if (!first_word_is_a_subcommand(app, argc, argv)) return 2;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help
    // A usage error: one line naming the option and the rule, exit 2 like any bad input.
    std::cerr << "enclose: error: " << e.what() << " (see --help)\n";
    return 2;
  }
  // -q: the reports on stdout are left out; warnings and errors still reach stderr.
  if (enclose::tools::quiet()) std::cout.setstate(std::ios::failbit);
  try {
    if (app.got_subcommand("run")) return run();
    if (app.got_subcommand("render")) return render();
    if (app.got_subcommand("dataset")) return dataset();
    if (app.got_subcommand("edge-bench")) return edge_bench();
    if (app.got_subcommand("footage")) return footage();
    if (app.got_subcommand("replay")) return replay();
    if (app.got_subcommand("bag")) return bag();
    if (app.got_subcommand("sweep")) return sweep();
    if (app.got_subcommand("budget")) return budget();
    if (app.got_subcommand("plot")) return plot();
  } catch (const std::exception& e) {
    // Runtime failures, exit 1: a write (files whole as before it, row files on whole rows,
    // a bag readable to its last whole record) or a run that cannot go on. Else bad input.
    const bool runtime = dynamic_cast<const enclose::tools::OutputError*>(&e) ||
                         dynamic_cast<const enclose::io::BagWriteError*>(&e) ||
                         dynamic_cast<const enclose::sim::RunError*>(&e);
    if (const auto* cv_error = dynamic_cast<const cv::Exception*>(&e)) {
      // OpenCV's own text spans lines and names its source files: keep the rule it states.
      std::cerr << "enclose: error: OpenCV failed in " << cv_error->func << ": " << one_line(cv_error->err) << "\n";
      return 1;
    }
    if (dynamic_cast<const std::bad_alloc*>(&e)) {
      std::cerr << "enclose: error: out of memory\n";
      return 1;
    }
    std::cerr << "enclose: error: " << one_line(e.what()) << "\n";
    return runtime ? 1 : 2;
  }
  return 1;
}
