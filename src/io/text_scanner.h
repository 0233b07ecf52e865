// Line-by-line tokenizer for text mesh formats, with line numbers for messages. Private to io/.
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "meshmorph/errors.h"

namespace meshmorph::detail {

class TextScanner {
 public:
  /// `continuation`: a backslash at the end of a line joins the next line (OBJ).
  /// `lines_before`: lines that precede `data` in the file (for bodies after a header).
  TextScanner(std::string_view data, std::string path, bool continuation = false, long lines_before = 0)
      : data_(data), path_(std::move(path)), continuation_(continuation), line_no_(lines_before), line_start_no_(lines_before) {}

  /// Advances to the next line that has a token (comments after '#' removed). False at the end.
  bool next_line() {
    while (pos_ < data_.size()) {
      ++line_no_;
      line_start_no_ = line_no_;
      std::string_view raw = raw_line();
      if (continuation_) {
        joined_.clear();
        while (true) {
          std::string_view t = trim_right(raw);
          if (t.empty() || t.back() != '\\') break;
          t.remove_suffix(1);
          joined_.append(t);
          joined_.push_back(' ');
          if (pos_ >= data_.size()) break;
          ++line_no_;
          raw = raw_line();
        }
        if (!joined_.empty()) {
          joined_.append(raw);
          raw = joined_;
        }
      }
      const std::size_t hash = raw.find('#');
      if (hash != std::string_view::npos) raw = raw.substr(0, hash);
      line_ = raw;
      cursor_ = 0;
      skip_space();
      if (cursor_ < line_.size()) return true;
    }
    return false;
  }

  /// The next whitespace-separated token of the current line, or "" at its end.
  std::string_view token() {
    skip_space();
    const std::size_t b = cursor_;
    while (cursor_ < line_.size() && !is_space(line_[cursor_])) ++cursor_;
    return line_.substr(b, cursor_ - b);
  }
  bool at_line_end() {
    skip_space();
    return cursor_ >= line_.size();
  }
  /// The rest of the current line, trimmed.
  std::string_view rest() {
    skip_space();
    return trim_right(line_.substr(cursor_));
  }

  double real(const char* what) { return parse_real(token(), what); }
  double parse_real(std::string_view t, const char* what) const {
    if (t.empty()) fail(std::string("missing ") + what);
    double v = 0;
    const char* b = t.data();
    if (*b == '+') ++b;
    const auto [p, ec] = std::from_chars(b, t.data() + t.size(), v);
    if (ec == std::errc::result_out_of_range) fail(std::string(what) + " '" + std::string(t) + "' is out of range");
    if (ec != std::errc() || p != t.data() + t.size())
      fail("non-numeric token '" + printable(t) + "' in " + what);
    if (!std::isfinite(v)) fail(std::string(what) + " '" + std::string(t) + "' is not finite");
    return v;
  }
  std::int64_t integer(const char* what) { return parse_integer(token(), what); }
  std::int64_t parse_integer(std::string_view t, const char* what) const {
    if (t.empty()) fail(std::string("missing ") + what);
    std::int64_t v = 0;
    const char* b = t.data();
    if (*b == '+') ++b;
    const auto [p, ec] = std::from_chars(b, t.data() + t.size(), v);
    if (ec != std::errc() || p != t.data() + t.size())
      fail("non-numeric token '" + printable(t) + "' in " + what + " (an integer is expected)");
    return v;
  }

  [[noreturn]] void fail(const std::string& message) const { throw InputError(path_, line_start_no_, message); }
  long line_number() const { return line_start_no_; }
  const std::string& path() const { return path_; }
  std::size_t offset() const { return pos_; }
  std::size_t size() const { return data_.size(); }

  static std::string printable(std::string_view t) {
    std::string s;
    for (char c : t.substr(0, 40)) s.push_back(static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) > 126 ? '?' : c);
    if (t.size() > 40) s += "...";
    return s;
  }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
  static std::string_view trim_right(std::string_view s) {
    while (!s.empty() && is_space(s.back())) s.remove_suffix(1);
    return s;
  }
  void skip_space() {
    while (cursor_ < line_.size() && is_space(line_[cursor_])) ++cursor_;
  }
  // The line at pos_, checked to be text and at most kMaxLine long (a file of garbage fails fast).
  std::string_view raw_line() {
    constexpr std::size_t kMaxLine = std::size_t{16} << 20;
    const std::size_t limit = std::min(data_.size(), pos_ + kMaxLine);
    std::size_t end = pos_;
    while (end < limit && data_[end] != '\n') {
      const auto u = static_cast<unsigned char>(data_[end]);
      if (u < 32 && !is_space(data_[end]))
        throw InputError(path_, line_no_, "binary data in a text file (byte 0x" + hex(u) + ")");
      ++end;
    }
    if (end == limit && limit < data_.size()) throw InputError(path_, line_no_, "line longer than 16 MiB: not a text mesh file");
    std::string_view raw = data_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return raw;
  }
  static std::string hex(unsigned char u) {
    const char* d = "0123456789abcdef";
    return {d[u >> 4], d[u & 15]};
  }

  std::string_view data_;
  std::string path_;
  bool continuation_;
  std::size_t pos_ = 0;
  long line_no_, line_start_no_;
  std::string_view line_;
  std::size_t cursor_ = 0;
  std::string joined_;
};

}  // namespace meshmorph::detail
