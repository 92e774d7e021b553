#include "enclose/control/barrier.hpp"

#include <cassert>
#include <cmath>

namespace enclose::control {

double ExponentialBound::value(double t) const {
  return (initial - final) * std::exp(-rate * t) + final;
}

double ExponentialBound::derivative(double t) const {
  return -rate * (initial - final) * std::exp(-rate * t);
}

FunnelValue Funnel::evaluate(double t) const {
  // One exponential serves both sides when they decay at the same rate (the usual case):
  // this runs at every integrator stage for every robot.
  const double xu = std::exp(-upper.rate * t);
  const double xl = lower.rate == upper.rate ? xu : std::exp(-lower.rate * t);
  const double du = upper.initial - upper.final, dl = lower.initial - lower.final;
  return FunnelValue{du * xu + upper.final, dl * xl + lower.final, -upper.rate * du * xu,
                     -lower.rate * dl * xl};
}

Funnel Funnel::constant(double eU, double eL) {
  return Funnel{ExponentialBound{eU, eU, 0.0}, ExponentialBound{eL, eL, 0.0}};
}

BarrierValue universal_barrier(double e, double OU, double OL) {
  assert(OU > 0.0 && OL > 0.0);
  assert(e > -OL && e < OU);
  const double a = OU - e;  // distance to the upper edge
  const double b = e + OL;  // distance to the lower edge
  BarrierValue r;
  // (16)
  r.eta = OU * OL * e / (a * b);
  // (17)
  r.deta_de = OU * OL * (OU * OL + e * e) / (a * a * b * b);
  r.deta_dOU = -OL * e * e / (a * a * b);
  r.deta_dOL = OU * e * e / (a * b * b);
  return r;
}

GuardedError guard_error(double e, double OU, double OL, double margin) {
  const double hi = OU * (1.0 - margin);
  const double lo = -OL * (1.0 - margin);
  if (std::isnan(e)) return GuardedError{0.0, true};
  if (e > hi) return GuardedError{hi, true};
  if (e < lo) return GuardedError{lo, true};
  return GuardedError{e, false};
}

}  // namespace enclose::control
