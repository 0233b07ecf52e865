#include "meshmorph/io/file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>

#include "meshmorph/errors.h"

namespace meshmorph {

MappedFile::MappedFile(const std::filesystem::path& path) : path_(path.string()) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT) throw InputError(path_, 0, "no such file");
    if (err == EACCES) throw InputError(path_, 0, "permission denied");
    throw InputError(path_, 0, std::string("cannot open: ") + std::strerror(err));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    throw InputError(path_, 0, "cannot stat");
  }
  if (S_ISDIR(st.st_mode)) {
    ::close(fd);
    throw InputError(path_, 0, "is a directory, not a mesh file");
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(path_, 0, "is not a regular file");
  }
  if (st.st_size == 0) {
    ::close(fd);
    throw InputError(path_, 0, "empty file");
  }
  size_ = static_cast<std::size_t>(st.st_size);
  void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) throw InputError(path_, 0, std::string("cannot read: ") + std::strerror(errno));
  ::madvise(p, size_, MADV_SEQUENTIAL);
  data_ = static_cast<const char*>(p);
}

MappedFile::~MappedFile() {
  if (data_) ::munmap(const_cast<char*>(data_), size_);
}

void check_output_path(const std::filesystem::path& output, std::span<const std::filesystem::path> inputs) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path dir = output.has_parent_path() ? output.parent_path() : fs::path(".");
  if (!fs::is_directory(dir, ec)) throw InputError(output.string(), 0, "output directory '" + dir.string() + "' does not exist");
  if (fs::is_directory(output, ec)) throw InputError(output.string(), 0, "output path is a directory");
  for (const fs::path& in : inputs)
    if (fs::exists(output, ec) && fs::equivalent(output, in, ec))
      throw InputError(output.string(), 0, "refusing to write over the input file " + in.string());
}

void write_atomically(const std::filesystem::path& path, const std::function<void(std::ostream&)>& write) {
  namespace fs = std::filesystem;
  std::random_device rd;
  const fs::path tmp = path.string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(rd() % 1000000);
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) throw IoError("cannot create " + tmp.string() + ": " + std::strerror(errno));
      write(out);
      out.flush();
      if (!out) throw IoError("cannot write " + path.string() + ": " + std::strerror(errno));
    }
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) throw IoError("cannot replace " + path.string() + ": " + ec.message());
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

}  // namespace meshmorph
