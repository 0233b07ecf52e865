// meshmorph check SOURCE TARGET [--json]: can these two meshes be morphed, and if not, why?
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "meshmorph/io/json.h"
#include "meshmorph/io/mesh_io.h"

namespace meshmorph::cli {

void print_diagnosis(const Diagnosis& d, std::ostream& out);

Command add_check(CLI::App& app, const GlobalOptions& global) {
  struct Opts {
    std::string source, target;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("check", "Say whether two meshes can be morphed (same genus and boundary loops, one component, manifold)");
  sub->add_option("SOURCE", o->source, "Source mesh file")->required();
  sub->add_option("TARGET", o->target, "Target mesh file")->required();
  sub->add_flag("--json", o->json, "Print the verdict and both diagnoses as JSON");
  return {sub, [o, &global] {
            PolygonSoup s = read_soup(o->source);
            PolygonSoup t = read_soup(o->target);
            const Diagnosis ds = diagnose(s), dt = diagnose(t);
            const std::string why = morph_incompatibility(ds, dt);
            if (o->json) {
              std::cout << nlohmann::json{{"morphable", why.empty()}, {"reason", why}, {"source", to_json(ds)}, {"target", to_json(dt)}}.dump(2)
                        << '\n';
            } else {
              print_diagnosis(ds, std::cout);
              print_diagnosis(dt, std::cout);
              std::cout << (why.empty() ? "morphable: yes" : "morphable: no: " + why) << '\n';
            }
            for (const Diagnosis* d : {&ds, &dt})
              if (d->faces_reoriented) warn(global, d->path + ": orientation was inconsistent; " + std::to_string(d->faces_reoriented) + " faces would be flipped on loading");
            if (!why.empty()) {
              std::cerr << "meshmorph: error: not morphable: " << why << '\n';
              return 2;
            }
            return 0;
          }};
}

}  // namespace meshmorph::cli
