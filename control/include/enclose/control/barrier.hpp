#pragma once
/// @file
/// Universal barrier function (16)-(17) and the precision funnels (14)-(15) of
/// Lu, Dai, Jin, "Adaptive Angle-Constrained Enclosing Control for Multirobot
/// Systems Using Bearing Measurements".

namespace enclose::control {

/// Value and time derivative of the two sides of a constraint -OL(t) < e < OU(t).
struct FunnelValue {
  double upper = 0.0;    ///< OU(t) > 0
  double lower = 0.0;    ///< OL(t) > 0 (the constraint is e > -OL)
  double d_upper = 0.0;  ///< dOU/dt
  double d_lower = 0.0;  ///< dOL/dt
};

/// One side of a funnel: O(t) = (O(0) - O_inf) exp(-rate t) + O_inf.
/// With rate = 0 or O(0) = O_inf it is the constant bound of Remark 8.
struct ExponentialBound {
  double initial = 0.0;  ///< O(0), at most the safety bound
  double final = 0.0;    ///< O_inf > 0
  double rate = 0.0;     ///< l >= 0 [1/s]

  double value(double t) const;
  double derivative(double t) const;
};

/// An asymmetric funnel -lower(t) < e < upper(t), each side exponential.
struct Funnel {
  ExponentialBound upper;
  ExponentialBound lower;

  FunnelValue evaluate(double t) const;
  /// The constant funnel equal to the safety bounds eU, eL (Remark 8).
  static Funnel constant(double eU, double eL);
};

/// The barrier's transformed error and its partial derivatives at one point.
struct BarrierValue {
  double eta = 0.0;       ///< eta = OU OL e / ((OU - e)(e + OL))               (16)
  double deta_de = 0.0;   ///< d eta / d e                                      (17)
  double deta_dOU = 0.0;  ///< d eta / d OU
  double deta_dOL = 0.0;  ///< d eta / d OL
};

/// Evaluates (16)-(17). Precondition: -OL < e < OU, OU > 0, OL > 0 (asserted);
/// callers that cannot guarantee it go through guard_error() first.
BarrierValue universal_barrier(double e, double OU, double OL);

/// Result of holding an error inside its funnel.
struct GuardedError {
  double e = 0.0;        ///< the error the law may use: strictly inside the funnel
  bool clamped = false;  ///< true when the guard altered the error (it was within
                         ///< `margin` of an edge, on it, or beyond it)
};

/// The barrier guard: a measured error at or outside (-OL, OU) (noise, sampling,
/// a bad frame) would make eta infinite or flip its sign. It is held inside the
/// funnel at `margin` (a fraction of the side's width) from the violated edge,
/// so the law stays finite and keeps pushing back. A NaN error is replaced by 0 (and
/// counted), never passed on.
GuardedError guard_error(double e, double OU, double OL, double margin);

}  // namespace enclose::control
