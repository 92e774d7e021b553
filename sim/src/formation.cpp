#include "enclose/sim/formation.hpp"

#include <cmath>

namespace enclose::sim {

namespace {
ConstrainedError constrained(double value, const Bounds& b, const control::FunnelValue& f) {
  ConstrainedError c;
  c.value = value;
  c.e = value - b.desired;
  c.funnel_lo = -f.lower;
  c.funnel_hi = f.upper;
  c.safe_lo = -b.e_lower();
  c.safe_hi = b.e_upper();
  return c;
}
}  // namespace

FormationErrors formation_errors(const Model& model, double t, const std::vector<BearingMeasurement>& truth) {
  const int n = model.n();
  const bool bearing = model.variant == control::Variant::bearing;
  FormationErrors f;
  f.radial.resize(n);
  f.alpha.resize(n);
  double sum_e = 0.0, sum_OU = 0.0, sum_OL = 0.0;
  for (int i = 0; i < n; ++i) {
    const RobotSpec& r = model.robots[i];
    f.radial[i] = constrained(bearing ? truth[i].beta : truth[i].rho, r.radial, r.law.radial_funnel.evaluate(t));
    if (i + 1 < n) {
      const control::FunnelValue fa = r.law.alpha_funnel.evaluate(t);
      const ConstrainedError& a = f.alpha[i] =
          constrained(control::separation_angle(truth[i].phi, truth[i + 1].phi, model.s), r.alpha, fa);
      sum_e += a.e;
      sum_OU += fa.upper;
      sum_OL += fa.lower;
    }
  }
  const Bounds closing = model.closing_alpha();
  ConstrainedError& a = f.alpha[n - 1];
  double sum_alpha = 0.0;
  for (int i = 0; i + 1 < n; ++i) sum_alpha += f.alpha[i].value;
  a.value = 2 * M_PI - sum_alpha;
  a.e = -sum_e;
  a.funnel_lo = -sum_OU;
  a.funnel_hi = sum_OL;
  a.safe_lo = -closing.e_lower();
  a.safe_hi = closing.e_upper();
  return f;
}

}  // namespace enclose::sim
