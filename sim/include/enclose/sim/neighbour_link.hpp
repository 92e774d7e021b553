#pragma once
/// @file
/// The neighbour link: how each robot's bearing reaches the robots that steer on it
/// (the leader-follower chain of laws (18)-(19)). A stage of its own, with its state in
/// the run's State, so that any measurement source can use it: the cameras' loop and the
/// ideal source alike.

#include <cstdint>
#include <deque>
#include <random>
#include <utility>
#include <vector>

#include "enclose/config/field_rules.hpp"
#include "enclose/sim/measurement.hpp"

namespace enclose::sim {

/// `measurement.link`: the radio between the robots.
struct LinkSpec {
  double latency = 0.0;  ///< [s] from a bearing's measurement to its delivery
  double loss = 0.0;     ///< probability that a message is lost
  /// A neighbour bearing older than this is counted as stale (it stays in use) [s].
  double timeout = 0.25;
  /// Each message carries the sender's bearing rate; the receiver extrapolates the
  /// bearing over the message's age (at most timeout).
  bool compensate = true;
  /// Whether it changes anything: a link without latency or loss delivers every bearing
  /// as it was measured, which is what the laws are given without one.
  bool active() const { return latency > 0 || loss > 0; }
};

template <class A>
void describe(A& a, LinkSpec& l) {
  a.number("latency", l.latency, config::at_least(0, "s"));
  a.number("loss", l.loss, config::in_closed_open(0, 1));
  a.number("timeout", l.timeout, config::any_number());
  a.choice("compensate", l.compensate, config::Names<bool>{{"true", true}, {"false", false}});
}

/// Everything the link carries from one frame to the next, per robot.
struct LinkState {
  /// A bearing on the link: delivered at deliver_at, measured at measured_at.
  struct Message {
    double deliver_at = 0;
    double measured_at = 0;
    double phi_rate = 0;  ///< the sender's bearing rate estimate [rad/s]
    BearingMeasurement m;
  };
  std::vector<BearingMeasurement> delivered;  ///< the last message as delivered (before extrapolation)
  std::vector<double> delivered_rate;
  std::vector<double> sent_at;                                      ///< when the bearing in `delivered` was measured
  std::vector<double> phi_rate;                                     ///< each robot's own bearing rate estimate [rad/s]
  std::vector<std::deque<std::pair<double, double>>> rate_history;  ///< (t, unwrapped phi) per robot
  std::vector<std::deque<Message>> in_flight;
  std::vector<std::int64_t> lost;   ///< per robot: its bearings lost on the link
  std::vector<std::int64_t> stale;  ///< per robot: frames its neighbours had only a bearing older than timeout

  explicit LinkState(int robots = 0);
};

/// One frame on the link at time t (dt after the last; `first`: the run's first frame,
/// when the robots start knowing each other's bearings): each robot's bearing `sent[i]`,
/// with its rate, goes out, and is lost where `down[i]` (a fault; `down` empty: no robot's
/// link is down) or with probability spec.loss (drawn from `rng`), else delivered
/// spec.latency later.
void transmit_bearings(const LinkSpec& spec, double t, double dt, bool first,
                       const std::vector<BearingMeasurement>& sent, const std::vector<char>& down, std::mt19937_64& rng,
                       LinkState& state);

/// What the neighbours hold of each robot's bearing at time t: the last delivered,
/// extrapolated over its age (at most spec.timeout) where spec.compensate.
void received_bearings(const LinkSpec& spec, double t, const LinkState& state, std::vector<BearingMeasurement>& out);

}  // namespace enclose::sim
