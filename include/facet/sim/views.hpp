#pragma once
/// @file
/// The simulation's reachable views are the calibration module's (facet/calib/reach.hpp), under
/// the names the simulation has always used.
#include <facet/calib/reach.hpp>

namespace facet::sim {

using calib::loadRobotSetup;
using calib::ReachedView;
using calib::reachView;
using calib::RobotSetup;
using calib::viewFromJoints;
using sensor::lookAt;

}  // namespace facet::sim
