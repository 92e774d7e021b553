#pragma once
/// @file
/// The closed loop: measurement source -> laws -> unicycles, in continuous time
/// (adaptive Dormand-Prince 5(4)) or sampled-data (zero-order hold at a fixed rate).

#include <stdexcept>
#include <Eigen/Core>
#include <atomic>
#include <vector>

#include "enclose/control/enclosing_law.hpp"
#include "enclose/sim/dynamics.hpp"
#include "enclose/sim/formation.hpp"
#include "enclose/sim/model.hpp"
#include "enclose/sim/state.hpp"

namespace enclose::sim {

/// One moment of a run as observers see it.
/// A run that cannot go on (a renderer failed, say): what it wrote so far stays whole.
/// The CLI reports it in one line with exit 1, a runtime failure, not bad input.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Snapshot {
  double t = 0.0;
  Eigen::Vector2d target = Eigen::Vector2d::Zero();
  std::vector<Eigen::Vector3d> pose;
  std::vector<double> vhat;
  std::vector<Measurement> truth;        ///< exact geometry at t
  std::vector<control::LawOutput> law;   ///< the command in force at t
  FormationErrors errors;                ///< from `truth`, computed once for every observer
  bool is_output = false;  ///< on the output grid (a trajectory row); else an integrator point
};

/// Receives every accepted integrator point (or control tick) and every output sample.
class Observer {
 public:
  virtual ~Observer() = default;
  virtual void observe(const Model& model, const Snapshot& snap) = 0;
};

/// Integrator settings and the measurement source come from the model and caller.
/// `stop` (optional) ends the run early at the next step when set, e.g. from SIGINT;
/// the state returned is where it stopped.
State simulate(const Model& model, MeasurementSource& source, Observer& observer,
               const std::atomic<bool>* stop = nullptr);

}  // namespace enclose::sim
