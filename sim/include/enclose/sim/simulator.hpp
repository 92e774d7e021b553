#pragma once
/// @file
/// The closed loop: measurement source -> laws -> unicycles, in continuous time
/// (adaptive Dormand-Prince 5(4)) or sampled-data (zero-order hold at a fixed rate).

#include <stdexcept>
#include <Eigen/Core>
#include <atomic>
#include <vector>

#include "enclose/control/enclosing_law.hpp"
#include "enclose/sim/formation.hpp"
#include "enclose/sim/measurement_source.hpp"
#include "enclose/sim/model.hpp"
#include "enclose/sim/state.hpp"

namespace enclose::sim {

/// A run that cannot go on (a renderer failed, say): what it wrote so far stays whole.
/// The CLI reports it in one line with exit 1, a runtime failure, not bad input.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One moment of a run as observers see it.
struct Snapshot {
  double t = 0.0;
  Eigen::Vector2d target = Eigen::Vector2d::Zero();
  std::vector<Eigen::Vector3d> pose;
  std::vector<double> vhat;
  std::vector<BearingMeasurement> truth;  ///< exact geometry at t
  std::vector<control::LawOutput> law;    ///< the command in force at t
  FormationErrors errors;                 ///< from `truth`, computed once for every observer
  bool is_output = false;                 ///< on the output grid (a trajectory row); else an integrator point
};

/// Receives every accepted integrator point (or control tick) and every output sample.
class Observer {
 public:
  virtual ~Observer() = default;
  virtual void observe(const Model& model, const Snapshot& snap) = 0;
};

/// Advances `state` by one control period and reports what it passes to `observer`:
/// in sampled mode one control tick (1 / (control_rate x prediction_substeps)) with the
/// output samples inside it; in continuous mode one accepted Dormand-Prince step (after
/// the trials it rejected) with the output samples it covers. The first step of a fresh
/// State also reports the t = 0 sample. `state` comes from State::initial(model, source),
/// or is a copy of such a State taken between steps (a snapshot). Returns false, doing
/// nothing, once the run is finished.
bool step(const Model& model, State& state, MeasurementSource& source, Observer& observer);

/// A loop over step() from State::initial(model, source) to model.duration. `stop`
/// (optional) ends the run early at the next step when set, e.g. from SIGINT; the state
/// returned is where it stopped.
State simulate(const Model& model, MeasurementSource& source, Observer& observer,
               const std::atomic<bool>* stop = nullptr);

/// The same loop from a given state (a snapshot) to the end.
State simulate(const Model& model, State state, MeasurementSource& source, Observer& observer,
               const std::atomic<bool>* stop = nullptr);

}  // namespace enclose::sim
