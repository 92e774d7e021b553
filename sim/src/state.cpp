#include "enclose/sim/state.hpp"

namespace enclose::sim {

State State::initial(const Model& model) {
  State s;
  for (const RobotSpec& r : model.robots) {
    s.pose.push_back(r.initial_pose);
    s.vhat.push_back(r.vhat0);
  }
  s.events.assign(model.robots.size(), EventCounts{});
  return s;
}

}  // namespace enclose::sim
