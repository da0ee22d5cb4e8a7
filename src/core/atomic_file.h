#pragma once
// Atomic output: write to "<path>.tmp.<pid>" then rename, so a crash never leaves a half file.
#include <functional>
#include <ostream>
#include <string>

namespace crackscan {

/// Writes `content` to `path` atomically; throws std::runtime_error naming the path on failure
/// (with the system's reason: "No space left on device", "File too large", ...). On failure
/// neither `path` nor the temporary file is left behind (an existing `path` is kept unchanged).
void writeFileAtomically(const std::string& path, const std::string& content);
/// Streams into a temporary file via `writer`, then renames over `path`.
void writeFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& writer);
/// Copies `from` to `to` atomically (temporary file, then rename); throws naming both paths.
void copyFileAtomically(const std::string& from, const std::string& to);
/// Creates a directory and its parents; throws naming the path on failure.
void ensureDirectory(const std::string& path);

}  // namespace crackscan
