#pragma once
/// @file
/// Formation errors from the true geometry: each constrained error with its
/// funnel and its safety bounds at one time.

#include <vector>

#include "enclose/sim/measurement.hpp"
#include "enclose/sim/model.hpp"

namespace enclose::sim {

/// One constrained error at one time: its value, its funnel (precision) and
/// its constant safety bounds, all as bounds on the error e.
struct ConstrainedError {
  double value = 0.0;                       ///< the angle (or range) itself
  double e = 0.0;                           ///< value - desired
  double funnel_lo = 0.0, funnel_hi = 0.0;  ///< -OL(t), OU(t)
  double safe_lo = 0.0, safe_hi = 0.0;      ///< -eL, eU
};

/// Robot i's radial error (beta or rho) and pair (i, i+1)'s separation error;
/// pair n is the closing pair alpha_{n,1} of (10), whose funnel is implied by the
/// others: e_{n,1} = -sum e_i lies in (-sum OU_i, sum OL_i).
struct FormationErrors {
  std::vector<ConstrainedError> radial;
  std::vector<ConstrainedError> alpha;
};

FormationErrors formation_errors(const Model& model, double t, const std::vector<BearingMeasurement>& truth);

}  // namespace enclose::sim
