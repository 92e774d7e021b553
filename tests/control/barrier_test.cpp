#include "enclose/control/barrier.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace enclose::control {
namespace {

// Samples an error in (-OL, OU), a fraction `edge` of the samples within 1e-3 of an edge.
double sample_inside(std::mt19937& rng, double OU, double OL) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double r = u(rng);
  if (r < 0.15) return OU * (1.0 - 1e-3 * u(rng) - 1e-6);
  if (r < 0.30) return -OL * (1.0 - 1e-3 * u(rng) - 1e-6);
  return -OL + (OU + OL) * (0.001 + 0.998 * u(rng));
}

TEST(UniversalBarrier, PartialsMatchCentralDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> width(0.005, 1.0);
  for (int k = 0; k < 5000; ++k) {
    const double OU = width(rng), OL = width(rng);
    const double e = sample_inside(rng, OU, OL);
    const BarrierValue b = universal_barrier(e, OU, OL);
    // Step small against the distance to the nearest edge so the difference stays inside.
    // Each step is small against the distance it changes, so it stays inside and
    // the round-off of a large eta does not swamp the difference.
    const double h = 1e-4 * std::min(OU - e, e + OL);
    const double hU = 1e-4 * (OU - e), hL = 1e-4 * (e + OL);
    const double de = (universal_barrier(e + h, OU, OL).eta - universal_barrier(e - h, OU, OL).eta) / (2 * h);
    const double dOU = (universal_barrier(e, OU + hU, OL).eta - universal_barrier(e, OU - hU, OL).eta) / (2 * hU);
    const double dOL = (universal_barrier(e, OU, OL + hL).eta - universal_barrier(e, OU, OL - hL).eta) / (2 * hL);
    const double scale_e = std::abs(b.deta_de) + 1.0;
    ASSERT_NEAR(b.deta_de, de, 1e-6 * scale_e) << "e=" << e << " OU=" << OU << " OL=" << OL;
    ASSERT_NEAR(b.deta_dOU, dOU, 1e-6 * (std::abs(b.deta_dOU) + 1.0)) << "e=" << e;
    ASSERT_NEAR(b.deta_dOL, dOL, 1e-6 * (std::abs(b.deta_dOL) + 1.0)) << "e=" << e;
  }
}

TEST(UniversalBarrier, LimitsAndZero) {
  const double OU = 0.3, OL = 0.1;
  EXPECT_EQ(universal_barrier(0.0, OU, OL).eta, 0.0);
  EXPECT_GT(universal_barrier(OU - 1e-9, OU, OL).eta, 1e6);
  EXPECT_LT(universal_barrier(-OL + 1e-9, OU, OL).eta, -1e6);
  // eta is strictly increasing in e: deta/de > 0 everywhere inside.
  double prev = -INFINITY;
  for (int k = 1; k < 1000; ++k) {
    const double e = -OL + (OU + OL) * k / 1000.0;
    const BarrierValue b = universal_barrier(e, OU, OL);
    EXPECT_GT(b.eta, prev);
    EXPECT_GT(b.deta_de, 0.0);
    prev = b.eta;
  }
}

// Inequality (29) of the proof: OU OL deta/de > eta^2, which turns the k terms into -k eta^4.
TEST(UniversalBarrier, ProofInequality29) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> width(0.005, 1.0);
  for (int k = 0; k < 5000; ++k) {
    const double OU = width(rng), OL = width(rng);
    const double e = sample_inside(rng, OU, OL);
    const BarrierValue b = universal_barrier(e, OU, OL);
    ASSERT_GT(OU * OL * b.deta_de, b.eta * b.eta * (1 - 1e-12));
  }
}

TEST(Funnel, ExponentialValueAndDerivative) {
  const ExponentialBound o{0.4, 0.01, 0.3};
  EXPECT_DOUBLE_EQ(o.value(0.0), 0.4);
  EXPECT_NEAR(o.value(100.0), 0.01, 1e-12);
  for (double t : {0.0, 0.5, 3.0, 20.0}) {
    const double h = 1e-6;
    EXPECT_NEAR(o.derivative(t), (o.value(t + h) - o.value(t - h)) / (2 * h), 1e-8);
    EXPECT_LE(o.derivative(t), 0.0);
  }
  const Funnel c = Funnel::constant(0.2, 0.1);
  const FunnelValue v = c.evaluate(5.0);
  EXPECT_EQ(v.upper, 0.2);
  EXPECT_EQ(v.lower, 0.1);
  EXPECT_EQ(v.d_upper, 0.0);
  EXPECT_EQ(v.d_lower, 0.0);
}

TEST(BarrierGuard, HoldsErrorsInsideAndFlagsThem) {
  const double OU = 0.2, OL = 0.1, m = 1e-3;
  EXPECT_FALSE(guard_error(0.05, OU, OL, m).clamped);
  EXPECT_EQ(guard_error(0.05, OU, OL, m).e, 0.05);
  for (double e : {0.2, 0.5, 1e9, double(INFINITY)}) {
    const GuardedError g = guard_error(e, OU, OL, m);
    EXPECT_TRUE(g.clamped);
    EXPECT_LT(g.e, OU);
    EXPECT_TRUE(std::isfinite(universal_barrier(g.e, OU, OL).eta));
  }
  for (double e : {-0.1, -0.3, -double(INFINITY)}) {
    const GuardedError g = guard_error(e, OU, OL, m);
    EXPECT_TRUE(g.clamped);
    EXPECT_GT(g.e, -OL);
    EXPECT_TRUE(std::isfinite(universal_barrier(g.e, OU, OL).eta));
  }
  const GuardedError n = guard_error(NAN, OU, OL, m);
  EXPECT_TRUE(n.clamped);
  EXPECT_EQ(n.e, 0.0);
}

}  // namespace
}  // namespace enclose::control
