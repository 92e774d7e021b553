#pragma once
/// @file
/// Where the controllers' measurements come from: the interface, and the ideal source
/// (exact geometry plus optional noise). The vision source (render -> perception) is in
/// enclose::sim_vision.

#include <Eigen/Core>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "enclose/sim/measurement.hpp"
#include "enclose/sim/model.hpp"
#include "enclose/sim/neighbour_link.hpp"
#include "enclose/sim/state.hpp"

namespace enclose::sim {

/// A source holds resources (renderers, detectors, a worker thread, a log); everything
/// that changes during a run is in its SourceState, which the run's State owns, so a
/// copied State continues exactly where the original would.
class MeasurementSource {
 public:
  virtual ~MeasurementSource() = default;
  /// This source's dynamic state at the start of a run (null: it has none).
  virtual std::unique_ptr<SourceState> initial_state(const Model& /*model*/) const { return nullptr; }
  /// Fills one measurement per robot at time t for the robots at `pose`, advancing
  /// `state` (this source's part of the run's State, from initial_state).
  virtual void measure(const Model& model, double t, const std::vector<Eigen::Vector3d>& pose, SourceState* state,
                       std::vector<BearingMeasurement>& out) = 0;
  /// What the neighbours hold of each robot's measurement at time t (a link with
  /// latency and loss, possibly extrapolated between messages); null: the
  /// measurements themselves.
  virtual const std::vector<BearingMeasurement>* communicated(double /*t*/, const SourceState* /*state*/) {
    return nullptr;
  }
};

/// The source's part of a State as the type it made; std::logic_error when the State was
/// made for another source (State::initial(model, source) makes the right one).
template <class T, class S>
T& source_state(S* state, const char* source_name) {
  auto* typed = dynamic_cast<T*>(state);
  if (!typed)
    throw std::logic_error(std::string(source_name) +
                           ": the State was not made for this source (use State::initial(model, source))");
  return *typed;
}

/// The ideal source's dynamic state: where its noise generator is, and its link's.
struct IdealSourceState final : SourceState {
  IdealSourceState(std::uint64_t seed, int robots) : rng(seed), link(robots) {}
  std::unique_ptr<SourceState> clone() const override { return std::make_unique<IdealSourceState>(*this); }
  std::mt19937_64 rng;  ///< the noise's draws, then the link's losses, per measurement
  LinkState link;
  double last_t = -1;  ///< the last measurement's time (none yet: negative)
};

/// Exact geometry plus optional zero-mean Gaussian noise from a seeded generator, and the
/// model's neighbour link where it has latency or loss.
class IdealMeasurementSource final : public MeasurementSource {
 public:
  explicit IdealMeasurementSource(const Model& model);
  std::unique_ptr<SourceState> initial_state(const Model& model) const override;
  void measure(const Model& model, double t, const std::vector<Eigen::Vector3d>& pose, SourceState* state,
               std::vector<BearingMeasurement>& out) override;
  /// Where the model's link has latency or loss, the bearings it has delivered
  /// (neighbour_link.hpp); else null, the measurements themselves.
  const std::vector<BearingMeasurement>* communicated(double t, const SourceState* state) override;

 private:
  MeasurementNoise noise_;
  LinkSpec link_;                             ///< the model's (communicated() is given no model)
  std::vector<BearingMeasurement> received_;  ///< communicated()'s answer
};

}  // namespace enclose::sim
