// FNV-1a 64: a small, stable, non-cryptographic hash for identities written into files
// (model hashes in envelope provenance, a calibration's trials, DDS instance keys). Stable
// across compilers and runs, unlike std::hash; not for anything an adversary controls.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace perch {

constexpr uint64_t kFnv1a64Offset = 1469598103934665603ull;

/// Continues the FNV-1a 64 hash `h` over `n` bytes at `p`.
inline uint64_t Fnv1a64(uint64_t h, const void* p, size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  return h;
}

/// FNV-1a 64 of `s`.
inline uint64_t Fnv1a64(std::string_view s, uint64_t h = kFnv1a64Offset) {
  return Fnv1a64(h, s.data(), s.size());
}

/// 16 lower-case hex digits.
inline std::string Hex64(uint64_t h) {
  char buf[20];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace perch
