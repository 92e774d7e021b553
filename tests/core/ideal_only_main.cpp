// A program that wants only the laws and the integrator: it loads a scenario, closes the
// loop on ideal measurements and prints the run's summary, linked against
// enclose::sim_core alone. CTest runs it and checks that the binary needs no OpenGL,
// OSMesa or EGL library (tests/CMakeLists.txt).
#include <iostream>

#include "enclose/sim/measurement_source.hpp"
#include "enclose/sim/metrics.hpp"
#include "enclose/sim/report.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: ideal_only SCENARIO.yaml\n";
    return 2;
  }
  try {
    enclose::sim::Model model = enclose::sim::load_scenario(argv[1]);
    model.measurement = enclose::sim::MeasurementKind::ideal;
    enclose::sim::IdealMeasurementSource source(model);
    enclose::sim::MetricsRecorder metrics(model);
    const enclose::sim::State final_state = enclose::sim::simulate(model, source, metrics);
    std::cout << enclose::sim::json_text(enclose::sim::summary_json(model, metrics, final_state, {}));
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "ideal_only: " << e.what() << "\n";
    return 2;
  }
}
