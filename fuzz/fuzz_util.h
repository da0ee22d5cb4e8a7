#pragma once
// Shared by the fuzz targets (docs/fuzzing.md). The readers take paths, so each input is written
// to a file in a per-process scratch folder (tmpfs when there is one). A reader may refuse an
// input only with the exceptions its header documents (std::runtime_error, std::invalid_argument)
// and a message naming the file; any other exception, or a message that does not name the file,
// aborts, which libFuzzer records as a finding like a sanitizer report.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace crackscan::fuzz {

/// $CRACKSCAN_FUZZ_TMP, else /dev/shm, else the system temp folder; one sub-folder per process,
/// removed at exit.
inline const std::string& scratchDir() {
  // Never destroyed: the exit handler below runs after static destructors would.
  static const std::string& dir = *new std::string([] {
    namespace fs = std::filesystem;
    const char* env = std::getenv("CRACKSCAN_FUZZ_TMP");
    std::error_code ec;
    const std::string base = env && *env ? env
                             : fs::is_directory("/dev/shm", ec) ? "/dev/shm"
                                                                 : fs::temp_directory_path().string();
    const std::string d = base + "/crackscan-fuzz-" + std::to_string(::getpid());
    fs::create_directories(d);
    std::atexit([] {
      std::error_code e;
      std::filesystem::remove_all(scratchDir(), e);
    });
    return d;
  }());
  return dir;
}

/// Writes the input to <scratch>/<name> (sub-folders created) and returns that path.
inline std::string writeInput(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::string path = scratchDir() + "/" + name;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path;
}

[[noreturn]] inline void finding(const char* kind, const std::string& source, const char* what) {
  std::fprintf(stderr, "fuzz finding: %s for %s: %s\n", kind, source.c_str(), what);
  std::abort();
}

/// Runs f(); accepts only std::runtime_error / std::invalid_argument whose message names `source`.
template <class F>
void expectReaderErrors(const std::string& source, F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    if (std::string(e.what()).find(source) == std::string::npos)
      finding("std::invalid_argument not naming the source", source, e.what());
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()).find(source) == std::string::npos)
      finding("std::runtime_error not naming the source", source, e.what());
  } catch (const std::exception& e) {
    finding("undocumented exception", source, e.what());
  } catch (...) {
    finding("non-std exception", source, "?");
  }
}

}  // namespace crackscan::fuzz
