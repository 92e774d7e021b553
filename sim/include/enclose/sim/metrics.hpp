#pragma once
/// @file
/// The run's safety / precision metrics accumulated over every integrator point
/// and output sample.

#include <limits>
#include <string>
#include <vector>

#include "enclose/sim/simulator.hpp"

namespace enclose::sim {

/// Extremes of one constrained error over a run.
struct ErrorStats {
  double min_safety_margin = std::numeric_limits<double>::infinity();     ///< min distance to a safety bound
  double min_precision_margin = std::numeric_limits<double>::infinity();  ///< min distance to the funnel
  double min_lower_safety_margin = std::numeric_limits<double>::infinity();
  double min_upper_safety_margin = std::numeric_limits<double>::infinity();
  double max_abs_e_tail = 0.0;  ///< over the last `tail` seconds
  double final_e = 0.0;
  bool violated_safety = false;
  bool violated_precision = false;
  void add(const ConstrainedError& c, bool in_tail);
};

/// Accumulates the summary of a run.
class MetricsRecorder final : public Observer {
 public:
  MetricsRecorder(const Model& model, double tail_seconds = 10.0);
  void observe(const Model& model, const Snapshot& snap) override;

  std::vector<ErrorStats> radial, alpha;
  /// Remark 6 only: the law's heading error e_theta (before its guard) against its
  /// funnel (precision) and the feasibility bound pi/2 (safety).
  std::vector<ErrorStats> heading;
  double min_robot_target_distance = std::numeric_limits<double>::infinity();  ///< centres [m]
  double min_robot_robot_distance = std::numeric_limits<double>::infinity();   ///< centres [m]
  double last_time = 0.0;
  bool non_finite_command = false;  ///< a NaN or inf ever reached (v, w)
  double tail_start = 0.0;

  bool violated_safety() const;
  bool violated_precision() const;
  double max_abs_tail(const std::vector<ErrorStats>& s) const;
};

/// Fans one snapshot stream out to several observers.
class ObserverList final : public Observer {
 public:
  void add(Observer& o) { list_.push_back(&o); }
  void observe(const Model& model, const Snapshot& snap) override {
    for (Observer* o : list_) o->observe(model, snap);
  }

 private:
  std::vector<Observer*> list_;
};

}  // namespace enclose::sim
