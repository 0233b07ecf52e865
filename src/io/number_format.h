// Shortest round-trip formatting of numbers for text writers. Private to io/.
#pragma once

#include <charconv>
#include <ostream>

namespace meshmorph::detail {

template <class T>
inline void put(std::ostream& out, T value) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, value);
  out.write(buf, r.ptr - buf);
}

}  // namespace meshmorph::detail
