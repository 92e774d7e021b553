#pragma once
// The scalar pieces of the laws (16)-(19), written once for any scalar type: double for
// the laws themselves, a forward-mode jet (jet.hpp) where Remark 6 needs their exact
// partial derivatives. Private to enclose::control.

#include <cmath>

namespace enclose::control::detail {

/// OU, OL and their rates at time t (a jet in t gives their time derivatives too).
template <class T>
struct FunnelTerms {
  T upper, lower, d_upper, d_lower;
};

/// `f`: any funnel whose upper and lower sides hold initial, final and rate (control::Funnel);
/// taken as a template so that these terms depend on no public header.
template <class T, class FunnelSides>
FunnelTerms<T> funnel_terms(const FunnelSides& f, const T& t) {
  using std::exp;
  // One exponential serves both sides when they decay at the same rate (the usual case):
  // this runs at every integrator stage for every robot.
  const T xu = exp(-f.upper.rate * t);
  const T xl = f.lower.rate == f.upper.rate ? xu : T(exp(-f.lower.rate * t));
  const double du = f.upper.initial - f.upper.final, dl = f.lower.initial - f.lower.final;
  return {du * xu + f.upper.final, dl * xl + f.lower.final, -f.upper.rate * du * xu, -f.lower.rate * dl * xl};
}

/// eta and its partials of (16)-(17) at e inside (-OL, OU).
template <class T>
struct BarrierTerms {
  T eta, deta_de, deta_dOU, deta_dOL;
};

template <class T>
BarrierTerms<T> barrier_terms(const T& e, const T& OU, const T& OL) {
  const T a = OU - e;  // distance to the upper edge
  const T b = e + OL;  // distance to the lower edge
  // (16), (17)
  return {OU * OL * e / (a * b), OU * OL * (OU * OL + e * e) / (a * a * b * b), -OL * e * e / (a * a * b),
          OU * e * e / (a * b * b)};
}

/// -k OU OL eta - eta/(deta/de) [ (deta/dOU OU')^2 + (deta/dOL OL')^2 ]: the bracket
/// shared by u1 and u2 of (18)-(19).
template <class T>
T barrier_core(const BarrierTerms<T>& b, const T& OU, const T& OL, const T& dOU, const T& dOL, double k) {
  const T a_u = b.deta_dOU * dOU;
  const T a_l = b.deta_dOL * dOL;
  return -k * OU * OL * b.eta - b.eta / b.deta_de * (a_u * a_u + a_l * a_l);
}

/// Lemma 1's smooth sign H / sqrt(H^2 + eps^2), used by u_hat and the adaptive laws.
template <class T>
T smooth_sign(const T& H, double eps) {
  using std::sqrt;
  return H / sqrt(H * H + eps * eps);
}

}  // namespace enclose::control::detail
