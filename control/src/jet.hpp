#pragma once
// A forward-mode jet: a value and its partial derivatives along N fixed directions, with
// the arithmetic and functions the laws use. Plain doubles, no expression templates: the
// heading law evaluates a few dozen of these per call and this keeps it allocation-free
// and within a small factor of the plain law. Private to enclose::control.

#include <array>
#include <cmath>

namespace enclose::control::detail {

template <int N>
struct Jet {
  double v = 0.0;
  std::array<double, N> d{};

  Jet() = default;
  Jet(double value) : v(value) {}  // NOLINT: a constant is a jet with zero partials
  /// The independent variable number `k` at `value`.
  static Jet variable(double value, int k) {
    Jet j(value);
    j.d[k] = 1.0;
    return j;
  }
  double value() const { return v; }
};

template <int N>
Jet<N> operator+(const Jet<N>& a, const Jet<N>& b) {
  Jet<N> r(a.v + b.v);
  for (int k = 0; k < N; ++k) r.d[k] = a.d[k] + b.d[k];
  return r;
}
template <int N>
Jet<N> operator-(const Jet<N>& a, const Jet<N>& b) {
  Jet<N> r(a.v - b.v);
  for (int k = 0; k < N; ++k) r.d[k] = a.d[k] - b.d[k];
  return r;
}
template <int N>
Jet<N> operator-(const Jet<N>& a) {
  Jet<N> r(-a.v);
  for (int k = 0; k < N; ++k) r.d[k] = -a.d[k];
  return r;
}
template <int N>
Jet<N> operator*(const Jet<N>& a, const Jet<N>& b) {
  Jet<N> r(a.v * b.v);
  for (int k = 0; k < N; ++k) r.d[k] = a.d[k] * b.v + a.v * b.d[k];
  return r;
}
template <int N>
Jet<N> operator/(const Jet<N>& a, const Jet<N>& b) {
  const double inv = 1.0 / b.v;
  Jet<N> r(a.v * inv);
  for (int k = 0; k < N; ++k) r.d[k] = (a.d[k] - r.v * b.d[k]) * inv;
  return r;
}
template <int N>
Jet<N> operator+(const Jet<N>& a, double b) {
  Jet<N> r = a;
  r.v += b;
  return r;
}
template <int N>
Jet<N> operator-(const Jet<N>& a, double b) {
  return a + (-b);
}
template <int N>
Jet<N> operator*(double a, const Jet<N>& b) {
  Jet<N> r(a * b.v);
  for (int k = 0; k < N; ++k) r.d[k] = a * b.d[k];
  return r;
}
template <int N>
Jet<N> operator*(const Jet<N>& a, double b) {
  return b * a;
}
template <int N>
Jet<N> operator/(double a, const Jet<N>& b) {
  return Jet<N>(a) / b;
}

// The chain rule for f(a): value f, derivative df.
template <int N>
Jet<N> chain(const Jet<N>& a, double f, double df) {
  Jet<N> r(f);
  for (int k = 0; k < N; ++k) r.d[k] = df * a.d[k];
  return r;
}
template <int N>
Jet<N> sin(const Jet<N>& a) {
  return chain(a, std::sin(a.v), std::cos(a.v));
}
template <int N>
Jet<N> cos(const Jet<N>& a) {
  return chain(a, std::cos(a.v), -std::sin(a.v));
}
template <int N>
Jet<N> exp(const Jet<N>& a) {
  const double e = std::exp(a.v);
  return chain(a, e, e);
}
template <int N>
Jet<N> sqrt(const Jet<N>& a) {
  const double s = std::sqrt(a.v);
  return chain(a, s, 0.5 / s);
}

}  // namespace enclose::control::detail
