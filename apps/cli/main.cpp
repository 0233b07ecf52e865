// meshmorph: morph one triangle mesh into another (Lee et al. 1999). See docs/cli.md.
#include <cstdio>
#include <iostream>

#include "commands.h"
#include "meshmorph/errors.h"

namespace meshmorph::cli {

void warn(const GlobalOptions& global, const std::string& message) {
  if (!global.quiet) std::cerr << "meshmorph: warning: " << message << '\n';
}

}  // namespace meshmorph::cli

int main(int argc, char** argv) {
  using namespace meshmorph;
  CLI::App app{"meshmorph: dense correspondence and morphs between triangle meshes of different connectivity", "meshmorph"};
  app.set_version_flag("--version", std::string("meshmorph ") + MESHMORPH_VERSION);
  app.require_subcommand(1);
  app.fallthrough();  // global options (--quiet) may also follow the subcommand
  cli::GlobalOptions global;
  app.add_flag("-q,--quiet", global.quiet, "Print no warnings or progress (errors are still printed)");
  const cli::Command commands[] = {cli::add_info(app, global), cli::add_check(app, global), cli::add_maps(app, global), cli::add_correspond(app, global),
                                   cli::add_morph(app, global), cli::add_verify(app, global), cli::add_render(app, global),
                                   cli::add_serve(app, global)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "meshmorph: error: " << e.what() << " (see meshmorph --help)\n";
    return 2;
  }
  try {
    for (const cli::Command& c : commands)
      if (c.app->parsed()) return c.run();
    return 2;
  } catch (const InputError& e) {
    std::cerr << "meshmorph: error: " << e.what() << '\n';
    return 2;
  } catch (const TopologyError& e) {
    std::cerr << "meshmorph: error: " << e.what() << '\n';
    return 2;
  } catch (const SolverError& e) {
    std::cerr << "meshmorph: error: " << e.what() << '\n';
    return 3;
  } catch (const IoError& e) {
    std::cerr << "meshmorph: error: " << e.what() << '\n';
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "meshmorph: error: out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "meshmorph: internal error: " << e.what() << '\n';
    return 1;
  }
}
