#pragma once
// Internal to sim: the JSON records that a scenario's result (result.cpp) and an evaluation's
// (evaluation.cpp) both write.
#include <facet/sim/pose_error.hpp>
#include <facet/sim/run.hpp>

#include <nlohmann/json.hpp>

namespace facet::sim::detail {

// A recognition score: its counts, precision, recall and mean pose error (mm, deg).
nlohmann::json recognitionJson(const RecognitionScore& r);
// Pose errors over views: their count, the mean and largest translation (mm) and rotation (deg).
nlohmann::json poseErrorJson(const PoseErrorStats& s);
// The reported pose's figures at the top, the integrated pose's (after the tracker's registration)
// under "integrated".
nlohmann::json poseErrorJson(const PoseErrorSummary& e);

}  // namespace facet::sim::detail
