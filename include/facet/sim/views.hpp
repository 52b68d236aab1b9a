#pragma once
/// @file
/// The simulation's reachable views are the calibration module's (facet/robot/reach.hpp), under
/// the names the simulation has always used.
#include <facet/robot/reach.hpp>

namespace facet::sim {

using robot::loadRobotSetup;
using robot::ReachedView;
using robot::reachView;
using robot::RobotSetup;
using robot::viewFromJoints;
using sensor::lookAt;

}  // namespace facet::sim
