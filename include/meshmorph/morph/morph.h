// The morph (paper §5): P(θ) = (1 − θ)·P_s + θ·P_t over the metamesh, θ = 0 the source, θ = 1 the
// target, and the temporal schedule θ(t) for t in [0, 1]. See docs/morph.md.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "meshmorph/metamesh/metamesh.h"

namespace meshmorph {

/// θ(t): linear (θ = t), cosine (½ − ½ cos πt: eases in and out) or keyframes t:θ joined by a
/// monotone cubic (Fritsch–Carlson: smooth, and never overshoots between keys).
struct Schedule {
  enum class Kind { linear, cosine, keyframes } kind = Kind::linear;
  std::vector<std::array<double, 2>> keys;  // keyframes: (t, θ), t strictly increasing in [0, 1]
  std::vector<double> slopes;               // keyframes: dθ/dt at each key
  double theta(double t) const;
  std::string describe() const;
};

/// Parses "linear", "cosine" or "keyframes:t:θ,t:θ,..." (at least two keys, t increasing in [0, 1],
/// θ in [0, 1]). Throws InputError with the reason.
Schedule parse_schedule(std::string_view text);

/// The metamesh at θ.
std::vector<Vec3> morph_positions(const Metamesh& m, double theta);

/// Area-weighted vertex normals (unit; zero for a vertex in no face of non-zero area).
std::vector<Vec3> vertex_normals(const std::vector<Vec3>& positions, const std::vector<std::array<std::uint32_t, 3>>& faces);

}  // namespace meshmorph
