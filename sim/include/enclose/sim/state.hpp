#pragma once
/// @file
/// The dynamic state of a run (MuJoCo's mjData): everything that changes as it runs, the
/// measurement source's and the integrator's memory included, so that a copy of a State
/// taken mid-run continues exactly as the original does. Also the closed-loop events it
/// counts instead of failing.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "enclose/control/enclosing_law.hpp"
#include "enclose/sim/measurement.hpp"
#include "enclose/sim/model.hpp"

namespace enclose::sim {

class MeasurementSource;

/// Anomalies of the closed loop, counted (never fatal).
struct EventCounts {
  std::int64_t guard_radial = 0;         ///< the barrier guard held e_beta (e_rho) inside its funnel
  std::int64_t guard_alpha = 0;          ///< ... held e_alpha inside its funnel
  std::int64_t guard_heading = 0;        ///< ... held e_theta inside its funnel (Remark 6)
  std::int64_t invalid_measurement = 0;  ///< a measurement the law could not use
  std::int64_t saturated = 0;            ///< commands scaled down to max_speed / max_turn_rate
};

/// A measurement source's own dynamic state (a vision loop's pans, tracks and link
/// queues; a noise generator's position). Opaque to the core, copied with the State.
class SourceState {
 public:
  virtual ~SourceState() = default;
  virtual std::unique_ptr<SourceState> clone() const = 0;
};

/// Owns a SourceState; copying the owner copies the state (deep), moving moves it.
class SourceStateCopy {
 public:
  SourceStateCopy() = default;
  explicit SourceStateCopy(std::unique_ptr<SourceState> state) : state_(std::move(state)) {}
  SourceStateCopy(const SourceStateCopy& other) : state_(other.state_ ? other.state_->clone() : nullptr) {}
  SourceStateCopy& operator=(const SourceStateCopy& other) {
    if (this != &other) state_ = other.state_ ? other.state_->clone() : nullptr;
    return *this;
  }
  SourceStateCopy(SourceStateCopy&&) noexcept = default;
  SourceStateCopy& operator=(SourceStateCopy&&) noexcept = default;
  ~SourceStateCopy() = default;

  SourceState* get() const { return state_.get(); }

 private:
  std::unique_ptr<SourceState> state_;
};

/// The integrator's memory between steps: what step() needs besides poses and estimates.
struct StepperState {
  bool started = false;                 ///< the first step has run (the t = 0 sample is out)
  bool finished = false;                ///< t reached the model's duration
  long next_output = 0;                 ///< index of the next output-grid sample
  std::vector<control::LawOutput> law;  ///< the command in force (continuous: the law at the state)
  // Continuous mode (Dormand-Prince 5(4), first-same-as-last).
  double h = 0.0;         ///< the next trial step [s]
  Eigen::VectorXd slope;  ///< the right-hand side at the state: the next step's first stage
  // Sampled mode.
  long tick = 0;                                    ///< control ticks taken
  std::vector<BearingMeasurement> measured;         ///< the last frame's measurements
  std::vector<BearingMeasurement> used;             ///< ... predicted from odometry to this tick
  std::vector<Eigen::Vector2d> anchor;              ///< per robot the target centre as last measured
  std::vector<std::vector<Eigen::Vector2d>> inner;  ///< per robot Remark 6's (v, w) per sub-interval
};

struct State {
  double t = 0.0;
  std::vector<Eigen::Vector3d> pose;  ///< per robot x, y, theta
  std::vector<double> vhat;           ///< per robot adaptive estimate
  std::vector<EventCounts> events;    ///< per robot
  std::int64_t steps = 0;             ///< accepted integrator steps (or control ticks)
  std::int64_t rejected_steps = 0;
  std::int64_t rhs_evaluations = 0;  ///< law evaluations for all robots together
  SourceStateCopy source;            ///< the measurement source's dynamic state
  StepperState stepper;

  bool finished() const { return stepper.finished; }

  /// The state at t = 0 for a source without dynamic state (no noise, no cameras).
  static State initial(const Model& model);
  /// The state at t = 0 with `source`'s own initial state.
  static State initial(const Model& model, const MeasurementSource& source);
};

}  // namespace enclose::sim
