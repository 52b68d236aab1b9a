#pragma once
// The parts of the module facet._facet (python/module.cpp calls each). Not API.

#include <pybind11/pybind11.h>

namespace facet::python {

void bindBrep(pybind11::module_& m);     // Camera, BRep, Face; brep.load, save, validate, from_json
void bindTracker(pybind11::module_& m);  // Tracker, ViewReport, Recognition
void bindTools(pybind11::module_& m);    // reconstruct, classify, Projector, Recognizer, Planner

}  // namespace facet::python
