// meshmorph render MESH -o IMAGE.png [--size WxH] [--azimuth A] [--elevation E] [--edges]
#include <iostream>

#include "commands.h"
#include "meshmorph/errors.h"
#include "meshmorph/io/file.h"
#include "meshmorph/io/mesh_io.h"
#include "meshmorph/io/render.h"

namespace meshmorph::cli {

Command add_render(CLI::App& app, const GlobalOptions&) {
  struct Opts {
    std::string mesh, output, size = "800x800";
    RenderOptions render;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("render", "Render a mesh with its vertex colours to a PNG (orthographic, lit from the camera)");
  sub->add_option("MESH", o->mesh, "Mesh file (.obj, .off, .ply, .stl)")->required();
  sub->add_option("-o,--output", o->output, "PNG file to write")->required();
  sub->add_option("--size", o->size, "Image size WIDTHxHEIGHT (default 800x800)");
  sub->add_option("--azimuth", o->render.azimuth, "Degrees around the vertical axis (default 30)");
  sub->add_option("--elevation", o->render.elevation, "Degrees above the horizon (default 15)");
  sub->add_flag("--edges", o->render.edges, "Draw the triangle edges");
  return {sub, [o] {
            const auto x = o->size.find('x');
            try {
              if (x == std::string::npos) throw std::invalid_argument("no x");
              o->render.width = std::stoi(o->size.substr(0, x));
              o->render.height = std::stoi(o->size.substr(x + 1));
            } catch (const std::exception&) {
              throw InputError("--size must be WIDTHxHEIGHT, e.g. 800x600 (got '" + o->size + "')");
            }
            const std::vector<std::filesystem::path> inputs = {o->mesh};
            check_output_path(o->output, inputs);
            render_png(read_soup(o->mesh), o->output, o->render);
            return 0;
          }};
}

}  // namespace meshmorph::cli
