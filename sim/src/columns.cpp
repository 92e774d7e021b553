#include "enclose/sim/columns.hpp"

#include <cctype>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "enclose/sim/report.hpp"

namespace enclose::sim {

namespace {

struct Entry {
  const char* file;      ///< "*": every file
  const char* quantity;  ///< the column's name without its robot number
  bool per_robot;        ///< written as QUANTITY_I, I the robot's number from 1
  const char* unit;
  const char* meaning;
};

// Angles are in radians, lengths in metres, times in seconds, throughout.
const Entry kColumns[] = {
    // trajectory.csv: one row per output sample (simulation.output_rate).
    {"trajectory.csv", "t", false, "s", "simulation time"},
    {"trajectory.csv", "x0", false, "m", "target centre, world x"},
    {"trajectory.csv", "y0", false, "m", "target centre, world y"},
    {"trajectory.csv", "x", true, "m", "robot's position (the unicycle's reference point), world x"},
    {"trajectory.csv", "y", true, "m", "robot's position, world y"},
    {"trajectory.csv", "theta", true, "rad", "robot's heading, world frame"},
    {"trajectory.csv", "v", true, "m/s", "forward speed command after the actuator limits"},
    {"trajectory.csv", "w", true, "rad/s", "turn rate command after the actuator limits"},
    {"trajectory.csv", "vhat", true, "m/s", "adaptive estimate of the target's speed bound (20)-(21)"},
    {"trajectory.csv", "phi", true, "rad", "true bearing of the target centre from the robot's sensor, world frame"},
    {"trajectory.csv", "beta", true, "rad", "true half-angle the target disk subtends at the sensor (5)"},
    {"trajectory.csv", "rho", true, "m", "true sensor-to-target-centre distance (position law, Remark 7)"},
    {"trajectory.csv", "e_beta", true, "rad", "subtended-angle error beta - beta_des, as the law measured it"},
    {"trajectory.csv", "lo_beta", true, "rad", "lower side of the beta error's funnel (negative)"},
    {"trajectory.csv", "hi_beta", true, "rad", "upper side of the beta error's funnel"},
    {"trajectory.csv", "e_rho", true, "m", "distance error rho - rho_des (position law)"},
    {"trajectory.csv", "lo_rho", true, "m", "lower side of the rho error's funnel (negative)"},
    {"trajectory.csv", "hi_rho", true, "m", "upper side of the rho error's funnel"},
    {"trajectory.csv", "theta_des", true, "rad", "heading the heading loop steers to (Remark 6)"},
    {"trajectory.csv", "e_theta", true, "rad", "heading error theta - theta_des (Remark 6)"},
    {"trajectory.csv", "lo_theta", true, "rad", "lower side of the heading funnel (negative)"},
    {"trajectory.csv", "hi_theta", true, "rad", "upper side of the heading funnel"},
    {"trajectory.csv", "alpha", true, "rad",
     "separation angle alpha_{i,i+1} between robot i's and robot i+1's bearings; for i = n the closing pair "
     "alpha_{n,1} = 2 pi - sum of the others (10)"},
    {"trajectory.csv", "e_alpha", true, "rad",
     "separation error alpha - alpha_des (the closing pair's is implied, not controlled)"},
    {"trajectory.csv", "lo_alpha", true, "rad", "lower side of the alpha error's funnel (negative)"},
    {"trajectory.csv", "hi_alpha", true, "rad", "upper side of the alpha error's funnel"},
    // trajectory_long.csv (run --long): trajectory.csv in long format.
    {"trajectory_long.csv", "t", false, "s", "simulation time"},
    {"trajectory_long.csv", "robot", false, "1", "robot number, from 1; empty for the target's quantities"},
    {"trajectory_long.csv", "quantity", false, "",
     "a trajectory.csv column without its robot number (x, theta, e_beta, ...; target_x and target_y for x0, y0)"},
    {"trajectory_long.csv", "value", false, "as trajectory.csv", "the value, in that column's unit"},
    // events.csv: one row per barrier-guard event or unusable measurement.
    {"events.csv", "t", false, "s", "time of the law evaluation"},
    {"events.csv", "robot", false, "1", "robot number, from 1"},
    {"events.csv", "event", false, "",
     "guard_beta / guard_rho / guard_alpha / guard_theta: the measured error was held inside its funnel by the "
     "guard margin; invalid_measurement: the law got no usable measurement"},
    {"events.csv", "e_measured", false, "rad or m", "the error as measured (rad; m for guard_rho)"},
    {"events.csv", "funnel_lo", false, "rad or m", "the funnel's lower side then"},
    {"events.csv", "funnel_hi", false, "rad or m", "the funnel's upper side then"},
    // vision.csv: one row per robot and camera frame.
    {"vision.csv", "t", false, "s", "frame time"},
    {"vision.csv", "robot", false, "1", "robot number, from 1"},
    {"vision.csv", "valid", false, "", "1: perception measured both edges"},
    {"vision.csv", "used", false, "", "1: the measurement reached the law (valid and not an outlier)"},
    {"vision.csv", "status", false, "", "perception's status (ok, too_small, too_occluded, no_tags, ...)"},
    {"vision.csv", "tracked", false, "", "1: the edges were found from the previous frame's prediction"},
    {"vision.csv", "held", false, "", "1: the law used a held, odometry-predicted measurement"},
    {"vision.csv", "outlier", false, "", "1: rejected, farther than measurement.outlier from the prediction"},
    {"vision.csv", "phi_meas", false, "rad", "measured bearing, world frame (nan when not valid)"},
    {"vision.csv", "beta_meas", false, "rad", "measured half subtended angle (nan when not valid)"},
    {"vision.csv", "phi_true", false, "rad", "true bearing, world frame"},
    {"vision.csv", "beta_true", false, "rad", "true half subtended angle"},
    {"vision.csv", "pan", false, "rad", "pan angle of the camera relative to the robot's heading"},
    {"vision.csv", "quality", false, "1", "perception's quality in [0, 1]"},
    // replay: measurements.csv, commands.csv.
    {"measurements.csv", "time", false, "s", "frame time (the footage's clock)"},
    {"measurements.csv", "phi", false, "rad", "measured bearing, world frame"},
    {"measurements.csv", "beta", false, "rad", "measured half subtended angle"},
    {"measurements.csv", "valid", false, "", "1: both edges measured"},
    {"measurements.csv", "status", false, "", "perception's status"},
    {"measurements.csv", "tracked", false, "", "1: found from the previous frame's prediction"},
    {"measurements.csv", "quality", false, "1", "perception's quality in [0, 1]"},
    {"measurements.csv", "sigma_phi", false, "rad", "1-sigma of phi from the line fits"},
    {"measurements.csv", "sigma_beta", false, "rad", "1-sigma of beta from the line fits"},
    {"measurements.csv", "left_u0", false, "px", "left tangent line: column at the reference row"},
    {"measurements.csv", "left_slope", false, "px/px",
     "left tangent line: du/dv, the world vertical's through its rows where the attitude is trusted"},
    {"measurements.csv", "left_v_ref", false, "px", "left tangent line: its reference row"},
    {"measurements.csv", "right_u0", false, "px", "right tangent line: column at the reference row"},
    {"measurements.csv", "right_slope", false, "px/px",
     "right tangent line: du/dv, the world vertical's through its rows where the attitude is trusted"},
    {"measurements.csv", "right_v_ref", false, "px", "right tangent line: its reference row"},
    {"measurements.csv", "tags", false, "", "AprilTag ids seen (space-separated)"},
    {"commands.csv", "time", false, "s", "frame time"},
    {"commands.csv", "valid", false, "", "1: the law had a measurement"},
    {"commands.csv", "v", false, "m/s", "forward speed command"},
    {"commands.csv", "w", false, "rad/s", "turn rate command"},
    {"commands.csv", "vhat", false, "m/s", "adaptive estimate of the target's speed bound"},
    {"commands.csv", "e_beta", false, "rad", "subtended-angle error"},
    {"commands.csv", "e_alpha", false, "rad", "separation error to the next robot"},
    {"commands.csv", "phi_next", false, "rad", "the next robot's bearing the law used"},
    // footage make: telemetry.csv, truth.csv.
    {"telemetry.csv", "time", false, "s", "frame time"},
    {"telemetry.csv", "pan", false, "rad", "camera pan relative to the heading"},
    {"telemetry.csv", "tilt", false, "rad", "camera tilt, positive looks down"},
    {"telemetry.csv", "heading", false, "rad", "robot heading, world frame"},
    {"telemetry.csv", "x", false, "m", "robot position, world x"},
    {"telemetry.csv", "y", false, "m", "robot position, world y"},
    {"truth.csv", "time", false, "s", "frame time"},
    {"truth.csv", "phi", false, "rad", "true bearing, world frame"},
    {"truth.csv", "beta", false, "rad", "true half subtended angle"},
    {"truth.csv", "phi_C", false, "rad", "true bearing in the camera frame"},
    {"truth.csv", "rho", false, "m", "true camera-to-target-centre distance"},
    {"truth.csv", "visible_fraction", false, "1", "fraction of the target's silhouette inside the image"},
    // edge-bench: results.csv, one row per image and method.
    {"results.csv", "file", false, "", "image file, relative to the image set"},
    {"results.csv", "group", false, "", "the spec's group"},
    {"results.csv", "method", false, "", "edge method (canny, gradient, area, model)"},
    {"results.csv", "distance", false, "m", "camera-to-target-centre distance of the view"},
    {"results.csv", "noise", false, "1", "Gaussian noise sigma as a fraction of full scale"},
    {"results.csv", "blur", false, "px", "defocus blur radius"},
    {"results.csv", "occluders", false, "1", "number of occluding boxes"},
    {"results.csv", "target_present", false, "", "1: the target is in the image"},
    {"results.csv", "detectable", false, "", "1: both tangent edges are visible (the labels say)"},
    {"results.csv", "valid", false, "", "1: perception reported a measurement"},
    {"results.csv", "status", false, "", "perception's status"},
    {"results.csv", "false_detection", false, "", "1: a measurement where there is no target"},
    {"results.csv", "error_left_px", false, "px", "signed distance of the left measured line from the labelled one"},
    {"results.csv", "error_right_px", false, "px", "signed distance of the right measured line from the labelled one"},
    {"results.csv", "error_phi_rad", false, "rad", "measured minus true bearing"},
    {"results.csv", "error_beta_rad", false, "rad", "measured minus true half subtended angle"},
    {"results.csv", "sigma_beta_rad", false, "rad", "perception's own 1-sigma of beta"},
    {"results.csv", "ms", false, "ms", "perception time for the image"},
    // sweep.csv: one row per run (swept keys are columns too, named by their key path).
    {"sweep.csv", "index", false, "", "run number (its folder runs/NNNNNN)"},
    {"sweep.csv", "seed", false, "", "the run's seed"},
    {"sweep.csv", "state", false, "", "ok, failed or missing"},
    {"sweep.csv", "safety_kept", false, "", "1: no safety bound crossed"},
    {"sweep.csv", "precision_kept", false, "", "1: no precision funnel crossed"},
    {"sweep.csv", "max_abs_e_radial_tail", false, "rad or m", "largest |e_beta| (|e_rho|) over the tail window"},
    {"sweep.csv", "max_abs_e_alpha_tail", false, "rad", "largest |e_alpha| of the controlled pairs, tail window"},
    {"sweep.csv", "max_abs_e_alpha_closing_tail", false, "rad", "largest |e_alpha| of the closing pair, tail window"},
    {"sweep.csv", "min_safety_margin", false, "1", "smallest distance to a safety bound, as a fraction of it"},
    {"sweep.csv", "min_precision_margin", false, "1", "smallest distance to a funnel side, as a fraction of it"},
    {"sweep.csv", "barrier_guard_events", false, "1", "law evaluations where the guard held an error"},
    {"sweep.csv", "min_robot_target_distance_m", false, "m", "closest robot-to-target-centre distance"},
    {"sweep.csv", "min_robot_robot_distance_m", false, "m", "closest distance between two robots"},
    {"sweep.csv", "wall_time_s", false, "s", "the run's wall-clock time"},
    {"sweep.csv", "error", false, "", "why a run failed"},
    {"sweep.csv", "case", false, "", "the run's case (`cases:` of the sweep file): its name"},
    // budget.csv: one row per step of enclose budget, each adding one imperfection.
    {"budget.csv", "step", false, "", "the step's number: 1 the ideal continuous loop, the last the full vision loop"},
    {"budget.csv", "name", false, "", "the step: what it adds (budget.json's adds says it in words)"},
    {"budget.csv", "state", false, "", "ok, failed or missing: the step's run"},
    {"budget.csv", "runs", false, "1", "the step's runs (one per seed); the figures are their medians"},
    {"budget.csv", "safety_kept", false, "1", "fraction of the step's runs that crossed no safety bound"},
    {"budget.csv", "precision_kept", false, "1", "fraction of the step's runs that crossed no precision funnel"},
    {"budget.csv", "max_abs_e_beta_tail", false, "rad", "largest |e_beta| over the tail window"},
    {"budget.csv", "max_abs_e_alpha_tail", false, "rad", "largest |e_alpha| of the controlled pairs, tail window"},
    {"budget.csv", "max_abs_e_alpha_closing_tail", false, "rad", "largest |e_alpha| of the closing pair, tail window"},
    {"budget.csv", "min_safety_margin", false, "1", "smallest distance to a safety bound, as a fraction of it"},
    {"budget.csv", "min_precision_margin", false, "1", "smallest distance to a funnel side, as a fraction of it"},
    {"budget.csv", "change_max_abs_e_beta_tail", false, "rad", "max_abs_e_beta_tail minus the step before's"},
    {"budget.csv", "change_max_abs_e_alpha_tail", false, "rad", "max_abs_e_alpha_tail minus the step before's"},
    {"budget.csv", "change_max_abs_e_alpha_closing_tail", false, "rad",
     "max_abs_e_alpha_closing_tail minus the step before's"},
    {"budget.csv", "change_min_safety_margin", false, "1", "min_safety_margin minus the step before's"},
    {"budget.csv", "change_min_precision_margin", false, "1", "min_precision_margin minus the step before's"},
    {"budget.csv", "phi_rms", false, "rad",
     "camera steps: RMS of measured minus true phi over the used measurements, pooled over the robots"},
    {"budget.csv", "beta_rms", false, "rad", "camera steps: the same for beta"},
    {"budget.csv", "invalid_measurements", false, "1", "law evaluations that got no measurement"},
    {"budget.csv", "run", false, "", "the step's run folder, relative to the budget folder"},
};

// "e_beta_12" -> ("e_beta", true); "x0" -> ("x0", false).
std::pair<std::string, bool> split_robot(const std::string& name) {
  const std::size_t us = name.rfind('_');
  if (us == std::string::npos || us + 1 == name.size()) return {name, false};
  for (std::size_t k = us + 1; k < name.size(); ++k)
    if (!std::isdigit(static_cast<unsigned char>(name[k]))) return {name, false};
  return {name.substr(0, us), true};
}

std::vector<std::string> header_of(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::string cell;
  for (char c : line) {
    if (c == ',') {
      names.push_back(cell);
      cell.clear();
    } else if (c != '\r') {
      cell += c;
    }
  }
  if (!line.empty()) names.push_back(cell);
  return names;
}

}  // namespace

std::optional<ColumnDoc> describe_column(const std::string& file, const std::string& name) {
  const auto [quantity, numbered] = split_robot(name);
  for (const Entry& e : kColumns) {
    if (file != e.file) continue;
    if (numbered && e.per_robot && quantity == e.quantity)
      return ColumnDoc{e.unit, std::string(e.meaning) + " (robot " + name.substr(quantity.size() + 1) + ")"};
    if (!e.per_robot && name == e.quantity) return ColumnDoc{e.unit, e.meaning};
  }
  // sweep.csv's swept axes are columns named by their scenario key path.
  if (file == "sweep.csv" && name.find('.') != std::string::npos)
    return ColumnDoc{"as the scenario key", "the value of the swept scenario key " + name + " in this run"};
  return std::nullopt;
}

nlohmann::ordered_json columns_json(const std::string& dir, const std::vector<std::string>& files) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  out["_about"] =
      "Units and meaning of every CSV column in this folder. Numbers are written in their shortest round-trip "
      "form; nan marks a missing value.";
  for (const std::string& f : files) {
    const std::filesystem::path path = std::filesystem::path(dir) / f;
    if (!std::filesystem::exists(path)) continue;
    nlohmann::ordered_json cols = nlohmann::ordered_json::object();
    for (const std::string& name : header_of(path)) {
      const std::optional<ColumnDoc> doc = describe_column(f, name);
      if (!doc)
        throw std::logic_error(path.string() + ": column '" + name + "' has no description (sim/src/columns.cpp)");
      cols[name] = {{"unit", doc->unit}, {"meaning", doc->meaning}};
    }
    out[f] = cols;
  }
  return out;
}

void write_columns_json(const std::string& dir, const std::vector<std::string>& files) {
  write_file_atomically((std::filesystem::path(dir) / "columns.json").string(),
                        columns_json(dir, files).dump(2) + "\n");
}

}  // namespace enclose::sim
