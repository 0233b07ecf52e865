// The features file shared by `maps`, `correspond` and `morph` (docs/formats.md, "Features"):
//   {"points": [{"source": 12, "target": 407, "name": "nose"}],
//    "lines":  [{"source": [12, 13, 19], "target": [407, 412, 420, 433], "name": "mouth"}],
//    "pins":   [{"source": 250, "target_xyz": [0.3, 0.1, 0.7], "name": "left ear"}]}
// Ids are 0-based vertex ids in file order; "source_xyz" / "target_xyz" give a position instead,
// snapped to the nearest vertex.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "meshmorph/geometry/vec.h"
#include "meshmorph/maps/maps.h"

namespace meshmorph {

enum class Side { source, target };

/// One side of a feature point or line vertex as written in the file: a file vertex id or a position.
struct FeatureRef {
  std::optional<std::uint32_t> id;
  std::optional<Vec3> xyz;
};

struct FeaturePairPoint {
  std::string name;
  FeatureRef side[2];  // [source, target]
};

struct FeaturePairLine {
  std::string name;
  std::vector<FeatureRef> side[2];
};

/// A pin as written in the file: a source vertex (id or position, snapped to the nearest vertex)
/// and the target point its image must be (a vertex id, or a position: the closest point of the
/// target surface, not snapped).
struct FeaturePairPin {
  std::string name;
  FeatureRef side[2];
};
struct FeatureFile {
  std::string path;
  std::vector<FeaturePairPoint> points;
  std::vector<FeaturePairLine> lines;
  std::vector<FeaturePairPin> pins;
};

/// Reads and checks the structure of a features file. Throws InputError naming the file, the
/// line of a JSON syntax error, and the feature (by name or index) of a structural error.
FeatureFile read_feature_file(const std::filesystem::path& path);

/// The same from the text of a features file; `name` stands for the file in messages.
FeatureFile parse_feature_file(std::string_view text, const std::string& name);

/// Feature pairs: points[i] of the source pairs with points[i] of the target; likewise lines.
/// A pin of the features file in Mesh ids: the source vertex becomes a base vertex of the source's
/// MAPS, and M0 takes it to the target vertex, or to the target surface point closest to target_xyz.
struct VertexPin {
  std::uint32_t source_vertex = 0;
  std::optional<std::uint32_t> target_vertex;
  std::optional<Vec3> target_xyz;
  std::string name;
};
struct FeaturePairs {
  Features source, target;
  std::vector<VertexPin> pins;
};

/// Both sides of a features file (features_for_side for each) and its pins. Throws InputError
/// naming the pin when its source vertex is out of range, a feature point, on a feature line or a
/// boundary (whose images are fixed), or pinned twice.
FeaturePairs feature_pairs(const FeatureFile& file, const Mesh& source, const Mesh& target);

/// The features of one side, as Mesh vertex ids of `mesh` (file ids mapped through
/// Mesh::input_vertex, positions snapped to the nearest vertex), validated (validate_features).
/// Throws InputError naming the feature when an id is out of range or names an unused vertex.
Features features_for_side(const FeatureFile& file, Side side, const Mesh& mesh);

/// The features of the pair the other way round: source and target exchanged (pins, which belong to
/// the source's base domain, must be empty).
FeaturePairs turned_round(const FeaturePairs& f);

/// Whether two feature sets hold the same vertices: the same points in order and the same lines
/// (names aside) — what a base domain made for one serves the other.
bool same_feature_vertices(const Features& a, const Features& b);

}  // namespace meshmorph
