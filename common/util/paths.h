// File paths named inside other files (a sweep's model_file and extends, a trials file's
// traces, a design's model_file) are relative to the file that names them.
#pragma once

#include <string>

namespace perch {

/// The directory part of `path` ("." when it has none).
inline std::string DirectoryOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

/// `name` as written in `file`: absolute names stay, others are taken relative to the
/// directory of `file`.
inline std::string RelativeToFile(const std::string& file, const std::string& name) {
  return !name.empty() && name[0] == '/' ? name : DirectoryOf(file) + "/" + name;
}

}  // namespace perch
