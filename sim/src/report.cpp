#include "enclose/sim/report.hpp"

#include "enclose/sim/simulator.hpp"  // RunError

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace enclose::sim {

std::string csv_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::ostream& operator<<(std::ostream& out, CsvNumber n) { return out << csv_number(n.value); }

std::string json_text(const nlohmann::json& document) {
  return document.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

namespace {

/// Writes all of `text` to `fd`; false (errno set) on a failed write.
bool write_all(int fd, const std::string& text) {
  const char* p = text.data();
  std::size_t left = text.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

bool sync_folder(const std::string& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool synced = ::fsync(fd) == 0;
  const int saved = errno;
  ::close(fd);
  errno = saved;
  return synced;
}

int write_whole_file_and_keep(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  const fs::path p(path);
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  // One temporary name per output, not per process: the command holds its folder's lock,
  // so a temporary found there is a killed run's, and it is replaced, not kept beside.
  const fs::path tmp = dir / ("." + p.filename().string() + ".tmp");
  // A failed write is a runtime failure (exit 1), not bad input.
  auto fail = [&](const std::string& why) { throw RunError(path + ": cannot write (" + why + ")"); };
  auto os_error = [] { return std::string(std::strerror(errno)); };
  auto close_and_fail = [&](int fd, const std::string& why) {
    ::close(fd);
    fail(why);
  };
  // An unnamed file in the folder (O_TMPFILE), written whole, fsync'ed (its data on disk
  // before it has a name: a power cut leaves the old file or the new one, never a name
  // on empty blocks), then given its name, and the folder fsync'ed (the name on disk).
  // A file that exists already is replaced the same way through the temporary name and
  // a rename over it; the name is held for the instant between the two calls, and a
  // run killed in that instant leaves the temporary, which the next write replaces.
  const int fd = ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
  if (fd >= 0) {
    if (!write_all(fd, text) || ::fsync(fd) != 0) close_and_fail(fd, os_error());
    const std::string self = "/proc/self/fd/" + std::to_string(fd);
    auto link_as = [&](const fs::path& name) {
      return ::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, name.c_str(), AT_SYMLINK_FOLLOW) == 0;
    };
    bool named = link_as(p);
    int link_errno = named ? 0 : errno;
    if (!named && link_errno == EEXIST) {
      std::error_code ec;
      fs::remove(tmp, ec);
      if (link_as(tmp)) {
        if (::rename(tmp.c_str(), p.c_str()) == 0) {
          named = true;
        } else {
          link_errno = errno;
          fs::remove(tmp, ec);
        }
      } else {
        link_errno = errno;
      }
    }
    if (named) {
      if (!sync_folder(dir.string())) close_and_fail(fd, "fsync of its folder: " + os_error());
      return fd;
    }
    ::close(fd);
    // linkat refused for a reason other than the file existing (no /proc, a file system
    // without O_TMPFILE links): the named temporary below reports the folder's own error.
    if (link_errno != ENOENT && link_errno != EXDEV && link_errno != EPERM && link_errno != EOPNOTSUPP &&
        link_errno != EINVAL)
      fail(std::strerror(link_errno));
  }
  // No O_TMPFILE on this file system: a named temporary beside it, fsync'ed, renamed over it.
  errno = 0;
  const int named_fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (named_fd < 0) fail(os_error());
  auto remove_and_fail = [&](const std::string& why) {
    std::error_code ec;
    fs::remove(tmp, ec);
    close_and_fail(named_fd, why);
  };
  if (!write_all(named_fd, text) || ::fsync(named_fd) != 0) remove_and_fail(os_error());
  if (::rename(tmp.c_str(), p.c_str()) != 0) remove_and_fail(os_error());
  if (!sync_folder(dir.string())) close_and_fail(named_fd, "fsync of its folder: " + os_error());
  return named_fd;
}

void write_file_atomically(const std::string& path, const std::string& text) {
  // The data went to disk with fsync: a close that fails now has lost nothing, but it is
  // said (a network file system reports write errors here).
  if (::close(write_whole_file_and_keep(path, text)) != 0)
    throw RunError(path + ": cannot write (" + std::strerror(errno) + ")");
}

TrajectoryCsvWriter::TrajectoryCsvWriter(std::ostream& out, int flush_every, std::ostream* long_out)
    : out_(out), flush_every_(flush_every), long_out_(long_out) {}

std::string TrajectoryCsvWriter::header(const Model& model) {
  const bool bearing = model.variant == control::Variant::bearing;
  const std::string rad = bearing ? "beta" : "rho";
  std::string h = "t,x0,y0";
  for (int i = 1; i <= model.n(); ++i) {
    const std::string k = std::to_string(i);
    h += ",x_" + k + ",y_" + k + ",theta_" + k + ",v_" + k + ",w_" + k + ",vhat_" + k + ",phi_" + k;
    // The bearing law logs beta; the position law logs beta too and its constrained rho.
    h += ",beta_" + k;
    if (!bearing) h += ",rho_" + k;
    h += ",e_" + rad + "_" + k + ",lo_" + rad + "_" + k + ",hi_" + rad + "_" + k;
    // Remark 6: the law's desired heading and its heading error with the funnel.
    if (model.heading_loop) h += ",theta_des_" + k + ",e_theta_" + k + ",lo_theta_" + k + ",hi_theta_" + k;
  }
  for (int i = 1; i <= model.n(); ++i) {
    const std::string k = std::to_string(i);
    h += ",alpha_" + k + ",e_alpha_" + k + ",lo_alpha_" + k + ",hi_alpha_" + k;
  }
  return h;
}

void TrajectoryCsvWriter::write_header(const Model& model) {
  if (header_written_) return;
  out_ << header(model) << '\n';
  header_written_ = true;
  if (!long_out_) return;
  *long_out_ << "t,robot,quantity,value\n";
  // x0, y0 are the target's; every other column is QUANTITY_ROBOT.
  const std::string h = header(model);
  std::size_t start = h.find(',') + 1;
  while (start <= h.size()) {
    std::size_t end = h.find(',', start);
    if (end == std::string::npos) end = h.size();
    const std::string name = h.substr(start, end - start);
    const std::size_t us = name.rfind('_');
    if (us == std::string::npos)
      long_columns_.emplace_back("", name == "x0" ? "target_x" : "target_y");
    else
      long_columns_.emplace_back(name.substr(us + 1), name.substr(0, us));
    start = end + 1;
  }
}

void TrajectoryCsvWriter::write_long(const std::vector<double>& row) {
  const std::string t = csv_number(row.front());
  for (std::size_t k = 1; k < row.size(); ++k) {
    const auto& [robot, quantity] = long_columns_[k - 1];
    *long_out_ << t << ',' << robot << ',' << quantity << ',' << csv_number(row[k]) << '\n';
  }
}

void TrajectoryCsvWriter::observe(const Model& model, const Snapshot& snap) {
  if (!snap.is_output) return;
  write_header(model);
  const bool bearing = model.variant == control::Variant::bearing;
  const FormationErrors& f = snap.errors;
  std::vector<double>& row = row_;
  row.clear();
  auto put = [&](double v) { row.push_back(v); };
  put(snap.t);
  put(snap.target.x());
  put(snap.target.y());
  for (int i = 0; i < model.n(); ++i) {
    put(snap.pose[i].x());
    put(snap.pose[i].y());
    put(snap.pose[i].z());
    put(snap.law[i].v);
    put(snap.law[i].w);
    put(snap.vhat[i]);
    put(snap.truth[i].phi);
    put(snap.truth[i].beta);
    if (!bearing) put(snap.truth[i].rho);
    put(f.radial[i].e);
    put(f.radial[i].funnel_lo);
    put(f.radial[i].funnel_hi);
    if (model.heading_loop) {
      const control::LawOutput& l = snap.law[i];
      put(l.heading_terms.theta_des);
      put(l.heading_terms.e_theta);
      put(-l.heading_funnel.lower);
      put(l.heading_funnel.upper);
    }
  }
  for (int i = 0; i < model.n(); ++i) {
    put(f.alpha[i].value);
    put(f.alpha[i].e);
    put(f.alpha[i].funnel_lo);
    put(f.alpha[i].funnel_hi);
  }
  char buf[32];
  for (std::size_t k = 0; k < row.size(); ++k) {
    if (k) out_ << ',';
    const double v = row[k];
    if (std::isfinite(v)) {
      const std::to_chars_result r = std::to_chars(buf, buf + sizeof buf, v);
      out_.write(buf, r.ptr - buf);
    } else {
      out_ << csv_number(v);
    }
  }
  out_ << '\n';
  if (long_out_) write_long(row);
  if (++rows_ % flush_every_ == 0) {
    out_.flush();
    if (long_out_) long_out_->flush();
  }
}

EventLogWriter::EventLogWriter(std::ostream& out) : out_(out) {
  out_ << "t,robot,event,e_measured,funnel_lo,funnel_hi\n";
}

void EventLogWriter::observe(const Model& model, const Snapshot& snap) {
  // Output samples re-show a command already seen (or re-evaluate it): events are
  // taken from the counted law evaluations only.
  if (snap.is_output) return;
  const std::string radial = model.variant == control::Variant::bearing ? "guard_beta" : "guard_rho";
  for (std::size_t i = 0; i < snap.law.size(); ++i) {
    const control::LawOutput& l = snap.law[i];
    auto row = [&](const std::string& kind, double e, const control::FunnelValue& f) {
      out_ << csv(snap.t) << ',' << i + 1 << ',' << kind << ',' << csv(e) << ',' << csv(-f.lower) << ',' << csv(f.upper)
           << '\n';
      ++rows_;
    };
    if (l.invalid_input) row("invalid_measurement", 0.0, l.radial_funnel);
    if (l.radial_guarded) row(radial, l.e_radial, l.radial_funnel);
    if (l.alpha_guarded) row("guard_alpha", l.e_alpha, l.alpha_funnel);
    if (l.heading_guarded) row("guard_theta", l.heading_terms.e_theta, l.heading_funnel);
  }
}

namespace {
// JSON has no infinity; an extreme that was never set is reported as null.
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

nlohmann::json stats_json(const ErrorStats& s) {
  return {{"min_safety_margin", finite_or_null(s.min_safety_margin)},
          {"min_lower_safety_margin", finite_or_null(s.min_lower_safety_margin)},
          {"min_upper_safety_margin", finite_or_null(s.min_upper_safety_margin)},
          {"min_precision_margin", finite_or_null(s.min_precision_margin)},
          {"max_abs_e_tail", s.max_abs_e_tail},
          {"final_e", s.final_e},
          {"violated_safety", s.violated_safety},
          {"violated_precision", s.violated_precision}};
}
}  // namespace

nlohmann::json summary_json(const Model& model, const MetricsRecorder& m, const State& st, const RunInfo& info) {
  const bool bearing = model.variant == control::Variant::bearing;
  const std::string rad = bearing ? "beta" : "rho";
  nlohmann::json robots = nlohmann::json::array(), pairs = nlohmann::json::array();
  std::int64_t guard_total = 0, invalid_total = 0;
  for (int i = 0; i < model.n(); ++i) {
    nlohmann::json r = stats_json(m.radial[i]);
    r["robot"] = i + 1;
    r["vhat_final"] = st.vhat[i];
    r["guard_events_" + rad] = st.events[i].guard_radial;
    r["guard_events_alpha"] = st.events[i].guard_alpha;
    if (model.heading_loop) {
      r["heading"] = stats_json(m.heading[i]);
      r["guard_events_theta"] = st.events[i].guard_heading;
    }
    r["invalid_measurements"] = st.events[i].invalid_measurement;
    r["saturated_commands"] = st.events[i].saturated;
    guard_total += st.events[i].guard_radial + st.events[i].guard_alpha + st.events[i].guard_heading;
    invalid_total += st.events[i].invalid_measurement;
    robots.push_back(r);
    nlohmann::json p = stats_json(m.alpha[i]);
    p["pair"] = {i + 1, i + 2 <= model.n() ? i + 2 : 1};
    p["closing_pair"] = i + 1 == model.n();
    pairs.push_back(p);
  }
  const double tail_r = m.max_abs_tail(m.radial);
  // The funnel bands bound the controlled pairs; the closing pair's error is their negated sum.
  const std::vector<ErrorStats> controlled(m.alpha.begin(), m.alpha.end() - 1);
  const double tail_a = m.max_abs_tail(controlled);
  nlohmann::json out = {
      {"scenario", model.name},
      {"law", bearing ? "bearing" : "position"},
      {"heading_loop", model.heading_loop},
      {"precision_constraints", model.precision},
      {"direction_s", model.s},
      {"time_mode", model.integrator.mode == TimeMode::continuous ? "continuous" : "sampled"},
      {"duration_s", model.duration},
      {"simulated_until_s", m.last_time},
      {"interrupted", info.interrupted},
      {"violated_safety", m.violated_safety()},
      {"violated_precision", m.violated_precision()},
      {"non_finite_command", m.non_finite_command},
      {"tail_window_s", model.duration - m.tail_start},
      {"max_abs_e_" + rad + "_tail", tail_r},
      {"max_abs_e_alpha_tail", tail_a},
      {"max_abs_e_alpha_closing_tail", m.alpha.back().max_abs_e_tail},
      {"min_robot_target_distance_m", finite_or_null(m.min_robot_target_distance)},
      {"min_robot_robot_distance_m", finite_or_null(m.min_robot_robot_distance)},
      {"robots", robots},
      {"pairs", pairs},
      {"barrier_guard_events", guard_total},
      {"invalid_measurements", invalid_total},
      {"steps", st.steps},
      {"rejected_steps", st.rejected_steps},
      {"rhs_evaluations", st.rhs_evaluations},
      {"wall_time_s", info.wall_time_s},
  };
  if (info.interrupted) {
    // A tail that was never reached is not a tail of 0.
    for (const std::string& k : {"max_abs_e_" + rad + "_tail", std::string("max_abs_e_alpha_tail"),
                                 std::string("max_abs_e_alpha_closing_tail")})
      out[k] = nullptr;
    for (const char* group : {"robots", "pairs"})
      for (nlohmann::json& e : out[group]) e["max_abs_e_tail"] = nullptr;
  }
  if (!model.generated_from.empty())
    out["initial_conditions"] = {{"generated_by", model.generated_from},
                                 {"draws_rejected", model.generated_rejections}};
  if (!model.overrides.empty()) out["overrides"] = model.overrides;
  if (model.heading_loop) {
    // The heading funnel is the controller's own constraint (Remark 6), reported beside
    // the formation's safety and precision rather than folded into them.
    bool violated = false;
    for (const ErrorStats& h : m.heading) violated = violated || h.violated_precision;
    out["violated_heading_funnel"] = violated;
    out["max_abs_e_theta_tail"] = info.interrupted ? nlohmann::json() : nlohmann::json(m.max_abs_tail(m.heading));
  }
  return out;
}

nlohmann::json camera_json(const perception::CameraModel& camera, const nlohmann::json& source) {
  const perception::Intrinsics& k = camera.intrinsics;
  return {{"width", k.width},
          {"height", k.height},
          {"fx", k.fx},
          {"fy", k.fy},
          {"cx", k.cx},
          {"cy", k.cy},
          {"distortion_model", perception::to_string(camera.distortion.model)},
          {"distortion", camera.distortion.coefficients()},
          {"source", source}};
}

}  // namespace enclose::sim
