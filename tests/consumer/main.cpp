// Runs the installed paper scenario on ideal measurements and projects a point with the
// installed camera model: enough to show the package's headers, libraries and data work.
#include <iostream>

#include "enclose/perception/camera.hpp"
#include "enclose/sim/measurement_source.hpp"
#include "enclose/sim/metrics.hpp"
#include "enclose/sim/scenario.hpp"
#include "enclose/sim/simulator.hpp"

int main() {
  enclose::sim::ScenarioOverrides overrides;
  overrides.duration = 5.0;
  const enclose::sim::Model model =
      enclose::sim::load_scenario(std::string(ENCLOSE_DATA_DIR) + "/datasets/scenarios/paper_matlab.yaml", overrides);
  enclose::sim::IdealMeasurementSource source(model);
  enclose::sim::MetricsRecorder metrics(model);
  enclose::sim::simulate(model, source, metrics);
  enclose::perception::CameraModel camera;
  const Eigen::Vector2d px = camera.project(Eigen::Vector3d(0, 0, 1));
  std::cout << "consumer: " << model.n() << " robots, safety kept: " << (!metrics.violated_safety() ? "yes" : "no")
            << ", principal point " << px.x() << " " << px.y() << "\n";
  return metrics.violated_safety() ? 1 : 0;
}
