// facet brep validate FILE | facet brep export FILE --ply OUT [--obj OUT]
#include <fmt/format.h>

#include "app/commands.hpp"
#include "facet/brep/io.hpp"
#include "facet/core/error.hpp"

namespace facet::app {

void addBrepCommand(CLI::App& app) {
  auto* brep = app.add_subcommand("brep", "Inspect B-Rep files (JSON)");
  brep->require_subcommand(1);

  auto* validate = brep->add_subcommand("validate", "Check every invariant; exit 1 with a list when any fails");
  static std::string validate_file;
  validate->add_option("FILE", validate_file, "B-Rep JSON file")->required();
  validate->callback([] {
    std::vector<brep::Violation> violations;
    brep::BRep b;
    try {
      b = brep::load(validate_file);
    } catch (const Error& e) {
      throw e.withContext(fmt::format("{} is not a valid B-Rep", validate_file));
    }
    violations = b.validate();
    if (!violations.empty()) {
      std::string list;
      for (const auto& v : violations) list += fmt::format("\n  [{}] {}", brep::toString(v.kind), v.message);
      throw Error(fmt::format("{}: {} invariant(s) violated:{}", validate_file, violations.size(), list));
    }
    fmt::print("{}: valid B-Rep: {} faces, {} edges, {} vertices\n", validate_file, b.faces().size(), b.numEdges(),
               b.vertices().size());
  });

  auto* exp = brep->add_subcommand("export", "Export a B-Rep to PLY (per-face colours) and/or OBJ");
  static std::string export_file, ply, obj;
  exp->add_option("FILE", export_file, "B-Rep JSON file")->required();
  exp->add_option("--ply", ply, "output PLY file");
  exp->add_option("--obj", obj, "output OBJ file");
  exp->callback([] {
    if (ply.empty() && obj.empty()) throw Error("brep export: give --ply OUT.ply and/or --obj OUT.obj");
    const brep::BRep b = brep::load(export_file);
    if (!ply.empty()) {
      brep::exportPly(b, ply);
      fmt::print("wrote {} ({} faces)\n", ply, b.faces().size());
    }
    if (!obj.empty()) {
      brep::exportObj(b, obj);
      fmt::print("wrote {} ({} faces)\n", obj, b.faces().size());
    }
  });
}

}  // namespace facet::app
