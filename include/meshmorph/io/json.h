// JSON forms of meshmorph's reports, for `--json`, report files and the editor's API.
#pragma once

#include <nlohmann/json_fwd.hpp>

#include "meshmorph/mesh/diagnosis.h"

namespace meshmorph {

/// The diagnosis as JSON; the fields are documented in docs/cli.md ("meshmorph info").
nlohmann::json to_json(const Diagnosis& d);

}  // namespace meshmorph
