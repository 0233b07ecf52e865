// Reading input files safely and writing outputs atomically.
#pragma once

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <span>
#include <string>
#include <string_view>

namespace meshmorph {

/// A read-only memory map of a whole regular file. Memory stays bounded by what is touched, so a
/// huge file of garbage costs only the pages read before its first error.
/// Throws InputError (naming the file) when it is missing, a directory, unreadable or empty.
class MappedFile {
 public:
  explicit MappedFile(const std::filesystem::path& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::string_view data() const { return {data_, size_}; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  const char* data_ = nullptr;
  std::size_t size_ = 0;
};

/// Throws InputError when `output` names the same file as one of `inputs` (outputs never replace
/// inputs) or when its directory does not exist.
void check_output_path(const std::filesystem::path& output, std::span<const std::filesystem::path> inputs = {});

/// Writes a file atomically: `write` fills a temporary file in the same directory, which then
/// replaces `path` by rename. On any failure the temporary is removed and `path` is unchanged.
/// Throws IoError when the file cannot be created or written.
void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write);

}  // namespace meshmorph
