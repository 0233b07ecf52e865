// The subcommands of the meshmorph CLI. Each registers itself on the app and returns an action that
// runs after parsing and gives the exit code (0 ok, 2 bad input or not morphable).
#pragma once

#include <CLI/CLI.hpp>
#include <chrono>
#include <functional>
#include <string>
#include <utility>

#include "meshmorph/io/mesh_io.h"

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
Command add_morph(CLI::App& app, const GlobalOptions& global);
Command add_verify(CLI::App& app, const GlobalOptions& global);
Command add_serve(CLI::App& app, const GlobalOptions& global);

/// Loads SOURCE and TARGET (warnings on stderr) and throws TopologyError when they cannot be morphed.
std::pair<LoadedMesh, LoadedMesh> load_morphable_pair(const std::string& source, const std::string& target, const GlobalOptions& global);

/// A warning on stderr unless --quiet.
void warn(const GlobalOptions& global, const std::string& message);

/// Seconds since t.
inline double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

/// Whether a picture output names a glTF binary (.glb, any case of the extension).
inline bool is_glb_path(const std::string& path) {
  return path.size() > 4 && (path.substr(path.size() - 4) == ".glb" || path.substr(path.size() - 4) == ".GLB");
}

}  // namespace meshmorph::cli
