#include "enclose/sim/neighbour_link.hpp"

#include <algorithm>

#include "enclose/perception/angles.hpp"

namespace enclose::sim {

using perception::wrap_pi;

namespace {
/// The bearings a rate is fitted to: a frame-to-frame difference would pass the
/// measurement noise straight on.
constexpr std::size_t kRateWindow = 6;
}  // namespace

LinkState::LinkState(int robots)
    : delivered(robots),
      delivered_rate(robots, 0.0),
      sent_at(robots, 0.0),
      phi_rate(robots, 0.0),
      rate_history(robots),
      in_flight(robots),
      lost(robots, 0),
      stale(robots, 0) {}

void transmit_bearings(const LinkSpec& spec, double t, double dt, bool first,
                       const std::vector<BearingMeasurement>& sent, const std::vector<char>& down, std::mt19937_64& rng,
                       LinkState& state) {
  // Each robot's bearing (with its rate) is delivered after the latency, unless lost;
  // the receiver extrapolates it over its age.
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (std::size_t i = 0; i < sent.size(); ++i) {
    if (sent[i].valid) {
      // The rate is the least-squares slope of the last few bearings (unwrapped).
      std::deque<std::pair<double, double>>& h = state.rate_history[i];
      const double unwrapped = h.empty() ? sent[i].phi : h.back().second + wrap_pi(sent[i].phi - h.back().second);
      h.emplace_back(t, unwrapped);
      while (h.size() > kRateWindow) h.pop_front();
      while (!h.empty() && t - h.front().first > kRateWindow * dt + 1e-9) h.pop_front();
      state.phi_rate[i] = 0.0;
      if (h.size() >= 3) {
        double mt = 0, mp = 0;
        for (const auto& [ht, hp] : h) {
          mt += ht;
          mp += hp;
        }
        mt /= h.size();
        mp /= h.size();
        double stt = 0, stp = 0;
        for (const auto& [ht, hp] : h) {
          stt += (ht - mt) * (ht - mt);
          stp += (ht - mt) * (hp - mp);
        }
        if (stt > 0) state.phi_rate[i] = stp / stt;
      }
    } else {
      state.rate_history[i].clear();
    }
    const bool is_down = !down.empty() && down[i];
    const bool lost = !first && (is_down || (spec.loss > 0 && uniform(rng) < spec.loss));
    if (lost)
      ++state.lost[i];
    else
      state.in_flight[i].push_back({t + spec.latency, t, state.phi_rate[i], sent[i]});
    if (first) {  // the robots start knowing each other's bearings
      state.delivered[i] = sent[i];
      state.sent_at[i] = t;
    }
    while (!state.in_flight[i].empty() && state.in_flight[i].front().deliver_at <= t + 1e-9) {
      state.delivered[i] = state.in_flight[i].front().m;
      state.delivered_rate[i] = state.in_flight[i].front().phi_rate;
      state.sent_at[i] = state.in_flight[i].front().measured_at;
      state.in_flight[i].pop_front();
    }
    // Counted, not acted on: stopping the follower on a stale bearing (tried) did worse
    // than steering on the last received one.
    if (state.delivered[i].valid && t - state.sent_at[i] > spec.timeout + 1e-9) ++state.stale[i];
  }
}

void received_bearings(const LinkSpec& spec, double t, const LinkState& state, std::vector<BearingMeasurement>& out) {
  out.resize(state.delivered.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i] = state.delivered[i];
    const double age = std::clamp(t - state.sent_at[i], 0.0, spec.timeout);
    if (spec.compensate && out[i].valid) out[i].phi = wrap_pi(out[i].phi + state.delivered_rate[i] * age);
  }
}

}  // namespace enclose::sim
