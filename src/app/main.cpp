// The `facet` command-line tool.
#include <fmt/format.h>

#include <cstdio>

#include "app/commands.hpp"
#include "facet/core/error.hpp"
#include "facet/version.hpp"

int main(int argc, char** argv) {
  CLI::App app{"facet: keeps a B-Rep world model of a table-top scene valid while it changes"};
  app.set_version_flag("--version", std::string("facet ") + facet::kVersion);
  app.require_subcommand(1);
  facet::app::addBrepCommand(app);
  facet::app::addDemoCommand(app);
  facet::app::addCalibrateCommand(app);
  facet::app::addReconstructCommand(app);
  facet::app::addRenderCommand(app);
  facet::app::addClassifyCommand(app);
  facet::app::addRunCommand(app);
  facet::app::addEvalCommand(app);
  facet::app::addExploreCommand(app);
  facet::app::addUpdateCommand(app);
  facet::app::addTrackCommand(app);
  facet::app::addRecognizeCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const facet::Error& e) {
    std::fflush(stdout);  // what the command printed comes before why it stopped
    fmt::print(stderr, "facet: error: {}\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fflush(stdout);
    fmt::print(stderr, "facet: unexpected error: {}\n", e.what());
    return 2;
  }
  return 0;
}
