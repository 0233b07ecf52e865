// Test meshes: real ones from Debian's libcgal-demo (extracted by scripts/fetch-test-data) by
// group, and small generated ones with known topology. Model: geometry-central's
// test/include/load_test_meshes.h.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

#include "meshmorph/io/mesh_io.h"
#include "meshmorph/mesh/polygon_soup.h"

namespace meshmorph::test {

/// Path of a libcgal-demo mesh; throws (failing the test) when the data was not extracted.
inline std::filesystem::path data_mesh(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(MESHMORPH_TEST_DATA) / name;
  if (!std::filesystem::exists(p))
    throw std::runtime_error(p.string() + " is missing: run scripts/fetch-test-data (needs libcgal-demo, see scripts/setup)");
  return p;
}

/// A real mesh with the topology it is known to have (from NOTES.md, checked by hand in `info`).
struct KnownMesh {
  std::string file;
  int genus;
  std::size_t boundary_loops;
  std::size_t components;
};

inline const std::vector<KnownMesh>& known_meshes() {
  static const std::vector<KnownMesh> meshes = {
      {"armadillo.off", 0, 0, 1},       {"cow.off", 0, 0, 1},   {"bull.off", 0, 0, 1},    {"elephant.off", 3, 0, 1},
      {"knot1.off", 1, 0, 1},           {"elk.off", 1, 0, 1},   {"femur.off", 2, 0, 1},   {"mannequin-devil.off", 0, 1, 1},
      {"head.off", 0, 3, 1},            {"pig.off", 0, 7, 1},   {"bones.off", 0, 0, 26},  {"dino.off", 0, 0, 1},
      {"cactus.off", 0, 0, 1},          {"knot2.off", 1, 0, 2}, {"refined_elephant.off", 3, 0, 1}};
  return meshes;
}

inline PolygonSoup make_soup(std::vector<Vec3> positions, std::vector<std::array<std::uint32_t, 3>> triangles) {
  PolygonSoup s;
  s.path = "generated";
  s.format = "generated";
  s.positions = std::move(positions);
  s.triangles = std::move(triangles);
  s.face_line.assign(s.triangles.size(), 0);
  return s;
}

/// An n x m grid of quads split in triangles over [0,1]^2 (a disk), consistently oriented.
inline PolygonSoup grid(std::uint32_t n, std::uint32_t m) {
  std::vector<Vec3> p;
  std::vector<std::array<std::uint32_t, 3>> t;
  for (std::uint32_t j = 0; j <= m; ++j)
    for (std::uint32_t i = 0; i <= n; ++i) p.push_back({double(i) / n, double(j) / m, 0});
  auto id = [&](std::uint32_t i, std::uint32_t j) { return j * (n + 1) + i; };
  for (std::uint32_t j = 0; j < m; ++j)
    for (std::uint32_t i = 0; i < n; ++i) {
      t.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      t.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return make_soup(std::move(p), std::move(t));
}

/// A torus of n x m quads split in triangles (genus 1, closed).
inline PolygonSoup torus(std::uint32_t n, std::uint32_t m) {
  std::vector<Vec3> p;
  std::vector<std::array<std::uint32_t, 3>> t;
  for (std::uint32_t i = 0; i < n; ++i)
    for (std::uint32_t j = 0; j < m; ++j) {
      const double u = 2 * std::numbers::pi * i / n, v = 2 * std::numbers::pi * j / m;
      p.push_back({(2 + std::cos(v)) * std::cos(u), (2 + std::cos(v)) * std::sin(u), std::sin(v)});
    }
  auto id = [&](std::uint32_t i, std::uint32_t j) { return (i % n) * m + (j % m); };
  for (std::uint32_t i = 0; i < n; ++i)
    for (std::uint32_t j = 0; j < m; ++j) {
      t.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      t.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return make_soup(std::move(p), std::move(t));
}

/// A Möbius strip of n quads (non-orientable, one boundary loop).
inline PolygonSoup moebius(std::uint32_t n) {
  std::vector<Vec3> p;
  std::vector<std::array<std::uint32_t, 3>> t;
  for (std::uint32_t i = 0; i < n; ++i) {
    const double u = 2 * std::numbers::pi * i / n;
    for (double s : {-0.3, 0.3})
      p.push_back({(1 + s * std::cos(u / 2)) * std::cos(u), (1 + s * std::cos(u / 2)) * std::sin(u), s * std::sin(u / 2)});
  }
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t a = 2 * i, b = 2 * i + 1;
    // After a full turn the strip's two sides swap: the last quad joins (a, b) to (1, 0).
    const std::uint32_t c = i + 1 < n ? 2 * (i + 1) : 1, d = i + 1 < n ? 2 * (i + 1) + 1 : 0;
    t.push_back({a, c, d});
    t.push_back({a, d, b});
  }
  return make_soup(std::move(p), std::move(t));
}

/// An octahedron (genus 0, 6 vertices, 8 faces).
inline PolygonSoup octahedron() {
  return make_soup({{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}},
                   {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}});
}

}  // namespace meshmorph::test
