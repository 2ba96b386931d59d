// printf-style formatting of one number into a std::string (report and log text).
#pragma once

#include <cstdio>
#include <string>

namespace perch {

/// `format` with one double conversion, e.g. Fmt("%.1f", 2.345) == "2.3".
inline std::string Fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace perch
