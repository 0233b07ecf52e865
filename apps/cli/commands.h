// The subcommands of the meshmorph CLI. Each registers itself on the app and returns an action that
// runs after parsing and gives the exit code (0 ok, 2 bad input or not morphable).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace meshmorph::cli {

struct GlobalOptions {
  bool quiet = false;
};

using Action = std::function<int()>;
struct Command {
  CLI::App* app;
  Action run;
};

Command add_info(CLI::App& app, const GlobalOptions& global);
Command add_check(CLI::App& app, const GlobalOptions& global);
Command add_maps(CLI::App& app, const GlobalOptions& global);
Command add_correspond(CLI::App& app, const GlobalOptions& global);
Command add_render(CLI::App& app, const GlobalOptions& global);

/// A warning on stderr unless --quiet.
void warn(const GlobalOptions& global, const std::string& message);

}  // namespace meshmorph::cli
