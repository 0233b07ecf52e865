// The Khronos glTF validator (npm gltf-validator in tools/gltf-validate) from a test.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

namespace meshmorph::test {

// The Khronos validator: no errors, no warnings, morph targets and an animation; and the targets
// counted in the file itself.
inline void expect_valid_glb(const std::filesystem::path& glb, std::size_t targets) {
  const std::string cmd = std::string("node ") + MESHMORPH_GLTF_VALIDATE + " " + glb.string() + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string text;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, p)) text.append(buf, n);
  const int rc = pclose(p);
  EXPECT_EQ(rc, 0) << text;
  const auto v = nlohmann::json::parse(text);
  EXPECT_EQ(v["errors"].get<int>(), 0) << text;
  EXPECT_EQ(v["warnings"].get<int>(), 0) << text;
  EXPECT_TRUE(v["morphTargets"].get<bool>());
  EXPECT_EQ(v["animations"].get<int>(), 1);
  // The JSON chunk of the .glb names every target.
  std::ifstream in(glb, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t at = bytes.find("\"targetNames\"");
  ASSERT_NE(at, std::string::npos);
  const std::string names = bytes.substr(at, bytes.find(']', at) - at);
  EXPECT_EQ(static_cast<std::size_t>(std::count(names.begin(), names.end(), ',')) + 1, targets) << names;
}

}  // namespace meshmorph::test
