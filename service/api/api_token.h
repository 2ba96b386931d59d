// The REST API's bearer token: anything that changes state (submit, cancel) needs
// `Authorization: Bearer TOKEN`. Generated at the first start (32 random bytes as hex, from
// the kernel's random source), stored with mode 0600 and read again at every later start.
#pragma once

#include <string>

#include "common/util/status.h"

namespace perch::api {

/// Reads the token in `path`, or creates the file (mode 0600, never overwriting one that
/// appears meanwhile) with a new token. `*created` says which; the caller prints a new
/// token once. A file readable by group or others is refused: chmod 600 it.
StatusOr<std::string> LoadOrCreateToken(const std::string& path, bool* created);

/// Where the token lives by default: beside the database, `DB.api-token`.
std::string DefaultTokenPath(const std::string& db);

/// True if `header` is "Bearer TOKEN" for `token` (compared in constant time).
bool BearerMatches(const std::string& header, const std::string& token);

}  // namespace perch::api
