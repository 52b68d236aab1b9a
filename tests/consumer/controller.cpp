// A controller's code: links only facet::tracker and integrates one view of a box on the table.
#include <facet/brep/shapes.hpp>
#include <facet/sensor/camera.hpp>
#include <facet/tracker/tracker.hpp>

#include <iostream>

int main() {
  facet::TrackerConfig config;
  config.projector.backend = facet::gpu::Backend::kCpu;  // runs where there is no Vulkan driver too
  facet::SceneTracker tracker(config);
  const auto box = facet::brep::BRep::build(facet::brep::shapes::box({0.1, 0.2, 0.3}));
  const auto report = tracker.integrate(box, facet::sensor::lookAt({0.0, -0.6, 0.6}, {0.0, 0.0, 0.0}));
  std::cout << "controller: " << report.changes.added.size() << " faces added, world has "
            << tracker.world().faces().size() << " faces\n";
  return tracker.world().faces().empty() ? 1 : 0;
}
