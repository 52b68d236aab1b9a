// The JSON format round-trips exactly and refuses broken documents; PLY and OBJ are well formed.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "facet/brep/database.hpp"
#include "facet/brep/io.hpp"
#include "facet/brep/shapes.hpp"
#include "facet/core/error.hpp"

namespace facet::brep {
namespace {

BRep sampleScene() {
  auto objects = shapes::sampleObjects();
  objects[1].hypothesis = 5;
  auto faces = shapes::tableScene(1.2, 0.8, objects);
  faces[3].support = 1234;
  return BRep::build(faces);
}

void expectSame(const BRep& a, const BRep& b) {
  ASSERT_EQ(a.faces().size(), b.faces().size());
  ASSERT_EQ(a.vertices().size(), b.vertices().size());
  ASSERT_EQ(a.halfedges().size(), b.halfedges().size());
  for (std::size_t v = 0; v < a.vertices().size(); ++v) EXPECT_EQ(a.vertices()[v].position, b.vertices()[v].position);
  for (std::size_t h = 0; h < a.halfedges().size(); ++h) {
    EXPECT_EQ(a.halfedges()[h].origin, b.halfedges()[h].origin);
    EXPECT_EQ(a.halfedges()[h].twin, b.halfedges()[h].twin);
  }
  for (std::size_t f = 0; f < a.faces().size(); ++f) {
    const Face& x = a.faces()[f];
    const Face& y = b.faces()[f];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.plane.normal, y.plane.normal);
    EXPECT_EQ(x.plane.offset_m, y.plane.offset_m);
    EXPECT_EQ(x.area_m2, y.area_m2);
    EXPECT_EQ(x.centroid, y.centroid);
    EXPECT_EQ(x.support, y.support);
    EXPECT_EQ(x.working_surface, y.working_surface);
    EXPECT_EQ(x.hypothesis, y.hypothesis);
    EXPECT_EQ(x.holes.size(), y.holes.size());
  }
}

TEST(BRepJson, RoundTripsExactly) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.123456789, -0.3, 0.7);
  const BRep original = sampleScene().transformed(T);  // awkward doubles
  const std::string text = toJson(original);
  const BRep back = fromJson(text);
  expectSame(original, back);
  EXPECT_EQ(toJson(back), text);
  EXPECT_TRUE(back.validate().empty());
}

TEST(BRepJson, SaveAndLoadFile) {
  const auto path = std::filesystem::temp_directory_path() / "facet_test_brep.json";
  const BRep original = sampleScene();
  save(original, path);
  expectSame(original, load(path));
  std::filesystem::remove(path);
}

void expectRefused(const std::string& text, const std::string& fragment) {
  try {
    (void)fromJson(text);
    FAIL() << "accepted a broken document; expected: " << fragment;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(BRepJson, RefusesTruncatedWrongVersionAndBrokenFaces) {
  const std::string good = toJson(sampleScene());
  EXPECT_NO_THROW((void)fromJson(good));
  expectRefused(good.substr(0, good.size() / 2), "not valid JSON (truncated?)");
  auto j = nlohmann::json::parse(good);
  j["version"] = 99;
  expectRefused(j.dump(), "version 99 is not supported");
  j = nlohmann::json::parse(good);
  j["format"] = "something-else";
  expectRefused(j.dump(), "'format' must be");
  j = nlohmann::json::parse(good);
  j["faces"][2].erase("outer");
  expectRefused(j.dump(), "face #2: missing field 'outer'");
  j = nlohmann::json::parse(good);
  j["faces"][2]["outer"][0] = 100000;
  expectRefused(j.dump(), "vertex index 100000 out of range");
  j = nlohmann::json::parse(good);
  j["faces"][3]["id"] = j["faces"][1]["id"];
  expectRefused(j.dump(), "used by more than one face");
  j = nlohmann::json::parse(good);
  j["vertices"][0] = {0.0, 0.0, 5.0};
  expectRefused(j.dump(), "is not planar");
  j = nlohmann::json::parse(good);
  j["faces"][0]["outer"] = {0, 1};
  expectRefused(j.dump(), "2 distinct vertices");
}

TEST(BRepJson, BrokenFixtureNamesTheFace) {
  try {
    (void)load(std::filesystem::path(FACET_SOURCE_DIR) / "tests/data/broken_hole_outside.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("face 7 (input #0): hole 0 lies (partly) outside"), std::string::npos)
        << e.what();
  }
}

TEST(BRepExport, PlyAndObjAreWellFormed) {
  const BRep b = sampleScene();
  const auto dir = std::filesystem::temp_directory_path();
  exportPly(b, dir / "facet_test.ply");
  exportObj(b, dir / "facet_test.obj");
  std::ifstream ply(dir / "facet_test.ply");
  std::string line;
  std::getline(ply, line);
  EXPECT_EQ(line, "ply");
  std::size_t vertices = 0, faces = 0;
  while (std::getline(ply, line) && line != "end_header") {
    std::istringstream ss(line);
    std::string a, b2;
    std::size_t n = 0;
    ss >> a >> b2 >> n;
    if (a == "element" && b2 == "vertex") vertices = n;
    if (a == "element" && b2 == "face") faces = n;
  }
  EXPECT_EQ(vertices, 3 * faces);
  std::size_t body = 0;
  while (std::getline(ply, line)) ++body;
  EXPECT_EQ(body, vertices + faces);
  std::ifstream obj(dir / "facet_test.obj");
  std::size_t groups = 0;
  while (std::getline(obj, line)) groups += line.rfind("g face_", 0) == 0 ? 1 : 0;
  EXPECT_EQ(groups, b.faces().size());
  EXPECT_NE(faceColor(0), faceColor(1));
}

// The object database (database.hpp): a folder of plain B-Rep files loads sorted by file name, each
// model named by its stem with its size computed from its vertices; names are unique, models keep
// the order they were added in, and `at` names a model it lacks.
TEST(ObjectDatabase, PlainBRepFolderLoadsByNameWithComputedSizeAndNamesAreUnique) {
  const auto dir = std::filesystem::temp_directory_path() / "facet_test_object_database";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  save(BRep::build(shapes::box({0.10, 0.10, 0.30})), dir / "tall.json");
  save(BRep::build(shapes::box({0.06, 0.08, 0.02})), dir / "flat.json");
  std::ofstream(dir / "notes.txt") << "not a model\n";
  const ObjectDatabase db = ObjectDatabase::load(dir);
  ASSERT_EQ(db.names(), (std::vector<std::string>{"flat", "tall"}));
  EXPECT_NEAR(db.at("tall").height_m, 0.30, 1e-12);
  EXPECT_NEAR(db.at("flat").height_m, 0.02, 1e-12);
  EXPECT_NEAR(db[0].radius_m, 0.05, 1e-12);  // half the diagonal of 60 x 80 mm
  EXPECT_TRUE(db[0].description.empty());
  EXPECT_FALSE(db[1].curved);
  EXPECT_EQ(db.find("tall"), &db[1]);
  EXPECT_EQ(db.find("round"), nullptr);

  ObjectDatabase more;
  more.add(db[1]);
  more.add(db[0]);
  EXPECT_EQ(more.names(), (std::vector<std::string>{"tall", "flat"}));  // insertion order, not sorted
  EXPECT_THROW(more.add(db[0]), Error);                                 // "flat" is there already
  EXPECT_THROW(more.add(ObjectModel{}), Error);                         // no name
  EXPECT_EQ(more.size(), 2u);
  try {
    (void)more.at("round");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'round'"), std::string::npos) << e.what();
  }
  // Saved, the folder has an index and reads back in the same order, sizes included.
  more.save(dir / "saved");
  const ObjectDatabase reloaded = ObjectDatabase::load(dir / "saved");
  EXPECT_EQ(reloaded.names(), more.names());
  EXPECT_NEAR(reloaded.at("tall").height_m, 0.30, 1e-12);
  // A file that is not a B-Rep is a file error naming the file.
  std::ofstream(dir / "broken.json") << "{";
  try {
    (void)ObjectDatabase::load(dir);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidFile);
    EXPECT_NE(std::string(e.what()).find("broken.json"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace facet::brep
