// Speed of the closed loop with ideal measurements. Run:
//   build/tests/sim_bench --benchmark_filter=Matlab
// Counters: law evaluations (all robots per evaluation) and accepted steps.
#include <benchmark/benchmark.h>

#include "enclose/control/enclosing_law.hpp"
#include "enclose/sim/metrics.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"

namespace {

using namespace enclose;

sim::Model matlab(double rtol_divisor, const char* name = "paper_matlab") {
  sim::Model m = sim::load_scenario(std::string(ENCLOSE_SOURCE_DIR) + "/datasets/scenarios/" + name + ".yaml");
  m.integrator.rtol /= rtol_divisor;
  return m;
}

// The 60 s MATLAB scenario in continuous mode, metrics included, at the
// scenario's tolerance divided by the argument: 10 is the tolerance the
// self-agreement test compares against (the benchmark target).
void run_continuous(benchmark::State& st, const sim::Model& m) {
  sim::State last;
  for (auto _ : st) {
    sim::MetricsRecorder metrics(m);
    sim::IdealMeasurementSource source(m);
    last = sim::simulate(m, source, metrics);
    benchmark::DoNotOptimize(last.pose.data());
  }
  st.counters["law_evaluations"] = static_cast<double>(last.rhs_evaluations);
  st.counters["steps"] = static_cast<double>(last.steps);
  st.counters["rtol"] = m.integrator.rtol;
}
void BM_MatlabContinuous(benchmark::State& st) { run_continuous(st, matlab(static_cast<double>(st.range(0)))); }
BENCHMARK(BM_MatlabContinuous)->ArgName("rtol_divisor")->Arg(1)->Arg(10)->Unit(benchmark::kMillisecond);

// One law evaluated over and over at a typical admissible input (the bearing nudged each
// time so nothing is hoisted out of the loop).
void run_law(benchmark::State& st, const control::RobotLawConfig& law) {
  control::LawInput in;
  in.t = 3.0;
  in.beta = 0.35;
  in.phi = 0.2;
  in.phi_next = 0.2 + 2 * M_PI / 5;
  in.vhat = 0.3;
  in.heading = 0.3;
  for (auto _ : st) {
    in.phi += 1e-9;
    benchmark::DoNotOptimize(control::enclosing_law(law, in));
  }
}

void BM_FollowerLaw(benchmark::State& st) { run_law(st, matlab(1.0).robots[0].law); }
BENCHMARK(BM_FollowerLaw);

// Remark 6's heading law (paper_matlab_d0.yaml): the same law plus u_id's exact partials by
// forward-mode AD and the heading terms. Target: within 3x of BM_FollowerLaw, no allocation.
void BM_HeadingLaw(benchmark::State& st) {
  const sim::Model m = matlab(1.0, "paper_matlab_d0");
  const bool driver = st.range(0) == 1;
  run_law(st, m.robots[driver ? m.n() - 1 : 0].law);
  st.SetLabel(driver ? "driver" : "follower");
}
BENCHMARK(BM_HeadingLaw)->ArgName("driver")->Arg(0)->Arg(1);

// The 60 s MATLAB scenario with the camera on the axle (Remark 6), continuous mode.
void BM_MatlabD0Continuous(benchmark::State& st) { run_continuous(st, matlab(1.0, "paper_matlab_d0")); }
BENCHMARK(BM_MatlabD0Continuous)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
