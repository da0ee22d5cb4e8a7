#include "core/atomic_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace crackscan {

namespace {

/// The reason of the last failed system call, for messages ("No space left on device").
std::string lastError() { return errno != 0 ? std::string(std::strerror(errno)) : std::string("unknown error"); }

}  // namespace

void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& writer) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  std::error_code ec;
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error(path + ": cannot open for writing (" + lastError() + ")");
    int err = 0;  // errno of the first failed write (ENOSPC, EFBIG, EIO)
    try {
      errno = 0;
      writer(f);
      if (!f) err = errno;
    } catch (...) {
      f.close();
      std::filesystem::remove(tmp, ec);
      throw;
    }
    if (f) {
      f.flush();
      if (f) f.close();  // close() writes what is still buffered: it can fail as well
      if (!f) err = errno;
    }
    if (!f) {
      errno = err;
      const std::string why = lastError();
      std::filesystem::remove(tmp, ec);
      throw std::runtime_error(path + ": write failed (" + why + ")");
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ec2;
    std::filesystem::remove(tmp, ec2);
    throw std::runtime_error(path + ": cannot rename temporary file: " + ec.message());
  }
}

void writeFileAtomically(const std::string& path, const std::string& content) {
  writeFileAtomically(path, [&](std::ostream& os) { os.write(content.data(), static_cast<std::streamsize>(content.size())); });
}

void copyFileAtomically(const std::string& from, const std::string& to) {
  std::ifstream in(from, std::ios::binary);
  if (!in) throw std::runtime_error(from + ": cannot open for copying to " + to);
  writeFileAtomically(to, [&](std::ostream& os) {
    if (in.peek() != std::ifstream::traits_type::eof()) os << in.rdbuf();  // an empty file inserts nothing
    if (in.bad()) throw std::runtime_error(from + ": read failed while copying to " + to);
  });
}

void ensureDirectory(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw std::runtime_error(path + ": cannot create directory: " + ec.message());
}

}  // namespace crackscan
