// Simulation with a recogniser choice: the scenario key "recognizer", the oracle's runs unchanged by
// the choice, the recognition score against the truth, and the validation scenarios with the facet
// recogniser (the tracker's recogniser stage) instead of the oracle.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>

#include "facet/core/error.hpp"
#include "facet/sim/run.hpp"

namespace facet::sim {
namespace {

const std::filesystem::path kSource = FACET_SOURCE_DIR;

RunParams paramsWith(RecognizerKind kind) {
  RunParams p = loadRunParams(kSource / "calib");
  p.recognizer = kind;
  return p;
}

const char* kMinimal = R"({"name": "x", "objects": [], "views": [{"eye": [0, -0.3, 0.45], "target": [0, 0.15, 0]}]})";

std::string withRecognizer(const std::string& value) {
  std::string text = kMinimal;
  text.insert(1, fmt::format(R"("recognizer": {}, )", value));
  return text;
}

TEST(SimRecognizerChoice, DefaultIsFacetAndTheNamesRoundTrip) {
  EXPECT_EQ(RunParams{}.recognizer, RecognizerKind::kFacet);
  for (const auto kind : {RecognizerKind::kFacet, RecognizerKind::kOracle})
    EXPECT_EQ(parseRecognizerKind(std::string(recognizerName(kind)), "test"), kind);
  EXPECT_EQ(recognizerName(RecognizerKind::kFacet), "facet");
  EXPECT_EQ(recognizerName(RecognizerKind::kOracle), "oracle");
}

TEST(SimRecognizerChoice, ScenarioKeyParsesBothNamesAndRoundTrips) {
  EXPECT_FALSE(parseScenario(kMinimal, "my.json").recognizer.has_value()) << "absent: the run's default";
  for (const char* name : {"facet", "oracle"}) {
    const Scenario s = parseScenario(withRecognizer(fmt::format("\"{}\"", name)), "my.json");
    ASSERT_TRUE(s.recognizer.has_value()) << name;
    EXPECT_EQ(recognizerName(*s.recognizer), name);
    const Scenario back = parseScenario(toJson(s), "mem");
    ASSERT_TRUE(back.recognizer.has_value()) << name;
    EXPECT_EQ(*back.recognizer, *s.recognizer);
    EXPECT_EQ(toJson(back), toJson(s));
  }
  EXPECT_EQ(toJson(parseScenario(kMinimal, "my.json")).find("recognizer"), std::string::npos)
      << "written only when given";
}

TEST(SimRecognizerChoice, UnknownOrMistypedRecognizerIsAClearError) {
  auto error = [](const std::string& text) -> std::pair<std::string, ErrorCode> {
    try {
      parseScenario(text, "my.json");
    } catch (const Error& e) {
      return {e.what(), e.code()};
    }
    return {"", ErrorCode::kBackend};
  };
  const auto [unknown, code] = error(withRecognizer("\"psychic\""));
  EXPECT_NE(unknown.find("my.json: recognizer 'psychic' is not one of facet, oracle"), std::string::npos) << unknown;
  EXPECT_EQ(code, ErrorCode::kInvalidArgument);
  const auto [mistyped, code2] = error(withRecognizer("3"));
  EXPECT_NE(mistyped.find("my.json: 'recognizer' must be a string"), std::string::npos) << mistyped;
  EXPECT_THROW(parseRecognizerKind("Facet", "--recognizer"), Error) << "names are exact";
}

// The oracle's run is what it was before the choice existed: a scenario that asks for the oracle
// under a runner whose default is facet runs exactly like a runner set to the oracle, and (the
// SimValidation and SimEvaluationBounds tests in test_sim.cpp, which now ask for the oracle
// explicitly) keeps meeting the figures of the revision before the recogniser stage.
TEST(SimRecognizerChoice, ScenarioOverridesTheRunsDefaultAndTheOracleRunIsUnchanged) {
  const auto db = loadDatabase(kSource / "data");
  Scenario s = loadScenario(kSource / "data" / "scenarios" / "removed.json");
  Runner oracle(paramsWith(RecognizerKind::kOracle), db);
  const ScenarioResult a = oracle.run(s);
  EXPECT_EQ(a.recognizer, RecognizerKind::kOracle);
  s.recognizer = RecognizerKind::kOracle;
  Runner facet_default(paramsWith(RecognizerKind::kFacet), db);
  const ScenarioResult b = facet_default.run(s);
  EXPECT_EQ(b.recognizer, RecognizerKind::kOracle);
  ASSERT_EQ(a.views.size(), b.views.size());
  for (std::size_t k = 0; k < a.views.size(); ++k) {
    EXPECT_EQ(a.views[k].added, b.views[k].added) << "view " << k;
    EXPECT_EQ(a.views[k].removed, b.views[k].removed) << "view " << k;
    EXPECT_EQ(a.views[k].validated, b.views[k].validated) << "view " << k;
    EXPECT_EQ(a.views[k].hypotheses, b.views[k].hypotheses) << "view " << k;
    EXPECT_EQ(a.views[k].recognitions, b.views[k].recognitions) << "view " << k;
    EXPECT_EQ(a.views[k].failures, b.views[k].failures) << "view " << k;
  }
  EXPECT_TRUE(a.passed());
  EXPECT_EQ(a.world.faces().size(), b.world.faces().size());
  // The oracle reports the placements it sees, 2 mm / 0.3° off at most by its noise: right ones.
  const RecognitionScore r = a.recognition();
  EXPECT_GT(r.hypotheses, 0u);
  EXPECT_GT(r.right, 0u);
  EXPECT_LT(r.meanTranslationError_m(), 0.005);
  EXPECT_LT(r.meanRotationError_rad(), 3.0 * std::numbers::pi / 180.0);
  for (const auto& v : a.views) {
    EXPECT_LE(v.recognition.right, v.recognition.hypotheses);
    EXPECT_LE(v.recognition.found, v.recognition.recognisable);
    EXPECT_LE(v.recognition.recognisable, v.recognition.present);
    EXPECT_EQ(v.recognitions.size(), v.recognition.hypotheses) << "one line per hypothesis";
  }
}

// The paper's validation (4.2) with the facet recogniser: the same expectations as with the oracle
// (test_sim.cpp, SimValidation), not loosened. A failure prints the hypotheses after every view and
// the false removals, so it says which hypothesis (or its absence) was wrong.
class SimValidationFacet : public ::testing::TestWithParam<std::string> {};

TEST_P(SimValidationFacet, ScenarioMeetsItsExpectedSetsWithTheFacetRecognizer) {
  const Scenario s = loadScenario(kSource / "data" / "scenarios" / (GetParam() + ".json"));
  Runner runner(paramsWith(RecognizerKind::kFacet), loadDatabase(kSource / "data"));
  const ScenarioResult r = runner.run(s);
  EXPECT_EQ(r.recognizer, s.recognizer.value_or(RecognizerKind::kFacet));
  ASSERT_EQ(r.views.size(), s.views.size());
  std::string log;
  for (const auto& v : r.views) {
    log += fmt::format("  view {} ({}): given {} hypotheses; after: {}\n", v.view, v.label, v.hypotheses,
                       describeRecognition(v.recognition));
    for (const auto& line : v.recognitions) log += fmt::format("    {}\n", line);
    for (const auto& f : v.false_removals)
      log += fmt::format("    false removal: world face {} of {} ({:.4f} m2, rule {})\n", f.face, f.owner, f.area_m2,
                         f.rule);
  }
  std::printf("%s (recognizer %s): %s\n%s", GetParam().c_str(), std::string(recognizerName(r.recognizer)).c_str(),
              r.passed() ? "passed" : "FAILED", log.c_str());
  for (std::size_t k = 0; k < s.views.size(); ++k) {
    for (const auto& f : r.views[k].failures) ADD_FAILURE() << GetParam() << " view " << k << ": " << f << "\n" << log;
  }
  EXPECT_TRUE(r.world.validate().empty());
  EXPECT_EQ(r.views.back().ghost_faces, 0u) << log;
  EXPECT_EQ(r.views.back().unexplained_faces, 0u) << "every final face has one owner by the bookkeeping";
}

INSTANTIATE_TEST_SUITE_P(Paper, SimValidationFacet,
                         ::testing::Values("unwanted_signal", "removed", "occluded_then_removed", "added",
                                           "validated"));

}  // namespace
}  // namespace facet::sim
