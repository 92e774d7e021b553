#include "enclose/sim/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace enclose::sim {

void ErrorStats::add(const ConstrainedError& c, bool in_tail) {
  // NaN (sensor inside the disk) counts as a violation of both.
  const double lo_s = c.e - c.safe_lo, hi_s = c.safe_hi - c.e;
  const double lo_p = c.e - c.funnel_lo, hi_p = c.funnel_hi - c.e;
  if (!(lo_s > 0 && hi_s > 0)) violated_safety = true;
  if (!(lo_p > 0 && hi_p > 0)) violated_precision = true;
  if (std::isnan(c.e)) {
    min_safety_margin = min_precision_margin = -std::numeric_limits<double>::infinity();
    return;
  }
  min_lower_safety_margin = std::min(min_lower_safety_margin, lo_s);
  min_upper_safety_margin = std::min(min_upper_safety_margin, hi_s);
  min_safety_margin = std::min({min_safety_margin, lo_s, hi_s});
  min_precision_margin = std::min({min_precision_margin, lo_p, hi_p});
  if (in_tail) max_abs_e_tail = std::max(max_abs_e_tail, std::abs(c.e));
  final_e = c.e;
}

MetricsRecorder::MetricsRecorder(const Model& model, double tail_seconds)
    : radial(model.n()),
      alpha(model.n()),
      heading(model.heading_loop ? model.n() : 0),
      tail_start(model.duration - tail_seconds) {}

void MetricsRecorder::observe(const Model& model, const Snapshot& snap) {
  const FormationErrors& f = snap.errors;
  const bool in_tail = snap.t >= tail_start - 1e-12;
  const int n = model.n();
  for (int i = 0; i < n; ++i) {
    radial[i].add(f.radial[i], in_tail);
    alpha[i].add(f.alpha[i], in_tail);
    if (model.heading_loop && !snap.law[i].invalid_input) {
      const control::LawOutput& l = snap.law[i];
      ConstrainedError c;
      c.e = c.value = l.heading_terms.e_theta;
      c.funnel_lo = -l.heading_funnel.lower;
      c.funnel_hi = l.heading_funnel.upper;
      c.safe_lo = -M_PI / 2;
      c.safe_hi = M_PI / 2;
      heading[i].add(c, in_tail);
    }
    min_robot_target_distance = std::min(min_robot_target_distance, (snap.pose[i].head<2>() - snap.target).norm());
    for (int j = i + 1; j < n; ++j)
      min_robot_robot_distance =
          std::min(min_robot_robot_distance, (snap.pose[i].head<2>() - snap.pose[j].head<2>()).norm());
    if (!std::isfinite(snap.law[i].v) || !std::isfinite(snap.law[i].w)) non_finite_command = true;
  }
  last_time = snap.t;
}

bool MetricsRecorder::violated_safety() const {
  auto any = [](const std::vector<ErrorStats>& v) {
    return std::any_of(v.begin(), v.end(), [](const ErrorStats& s) { return s.violated_safety; });
  };
  return any(radial) || any(alpha);
}

bool MetricsRecorder::violated_precision() const {
  auto any = [](const std::vector<ErrorStats>& v) {
    return std::any_of(v.begin(), v.end(), [](const ErrorStats& s) { return s.violated_precision; });
  };
  return any(radial) || any(alpha);
}

double MetricsRecorder::max_abs_tail(const std::vector<ErrorStats>& s) const {
  double m = 0.0;
  for (const ErrorStats& e : s) m = std::max(m, e.max_abs_e_tail);
  return m;
}

}  // namespace enclose::sim
