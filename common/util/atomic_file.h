// Writing a file so that readers see either the old one or the whole new one, never half:
// the text goes to PATH.tmp, which is flushed to disk and renamed over PATH.
#pragma once

#include <string>

#include "common/util/status.h"

namespace perch {

/// Writes `text` to `path` atomically; errors name the path and the reason.
Status WriteFileAtomically(const std::string& path, const std::string& text);

/// Renames `from` over `to` (same directory), naming `to` in the error.
Status RenameIntoPlace(const std::string& from, const std::string& to);

}  // namespace perch
