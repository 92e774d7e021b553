#include "enclose/control/barrier.hpp"

#include <cassert>
#include <cmath>

#include "law_terms.hpp"

namespace enclose::control {

double ExponentialBound::value(double t) const { return (initial - final) * std::exp(-rate * t) + final; }

double ExponentialBound::derivative(double t) const { return -rate * (initial - final) * std::exp(-rate * t); }

FunnelValue Funnel::evaluate(double t) const {
  const detail::FunnelTerms<double> f = detail::funnel_terms(*this, t);
  return FunnelValue{f.upper, f.lower, f.d_upper, f.d_lower};
}

Funnel Funnel::constant(double eU, double eL) {
  return Funnel{ExponentialBound{eU, eU, 0.0}, ExponentialBound{eL, eL, 0.0}};
}

BarrierValue universal_barrier(double e, double OU, double OL) {
  assert(OU > 0.0 && OL > 0.0);
  assert(e > -OL && e < OU);
  const detail::BarrierTerms<double> b = detail::barrier_terms(e, OU, OL);
  return {b.eta, b.deta_de, b.deta_dOU, b.deta_dOL};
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
