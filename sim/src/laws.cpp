#include "enclose/sim/laws.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace enclose::sim {

void evaluate_laws(const Model& model, double t, const std::vector<double>& vhat,
                   const std::vector<Eigen::Vector3d>& pose, const std::vector<BearingMeasurement>& meas,
                   std::vector<control::LawOutput>& out, const std::vector<BearingMeasurement>* neighbour_meas) {
  const std::vector<BearingMeasurement>& sent = neighbour_meas ? *neighbour_meas : meas;
  const int n = model.n();
  out.resize(n);
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < n; ++i) {
    const RobotSpec& r = model.robots[i];
    control::LawInput in;
    in.t = t;
    in.phi = meas[i].valid ? meas[i].phi : kNaN;
    in.beta = meas[i].beta;
    in.rho = meas[i].rho;
    in.heading = pose[i].z();
    in.vhat = vhat[i];
    if (r.law.role == control::Role::follower) in.phi_next = sent[i + 1].valid ? sent[i + 1].phi : kNaN;
    out[i] = control::enclosing_law(r.law, in);
    limit_command(model, out[i]);
  }
}

void limit_command(const Model& model, control::LawOutput& o) {
  const double scale = std::min({1.0, model.max_speed / std::abs(o.v), model.max_turn_rate / std::abs(o.w)});
  if (scale < 1.0) {
    o.v *= scale;
    o.w *= scale;
    o.ps_dot *= scale;
    o.saturated = true;
  }
}

}  // namespace enclose::sim
