// A file written piece by piece and put in place atomically: the text goes to PATH.tmp
// through a buffered stream (memory stays bounded however large the file) and Commit()
// flushes it to disk and renames it over PATH, so a reader sees the previous file or the
// whole new one (as WriteFileAtomically, common/util/atomic_file.h, for whole strings).
// An uncommitted StreamFile removes its PATH.tmp when destroyed.
//
// Thread-safety: one writer per object.
#pragma once

#include <cstdio>
#include <string>
#include <string_view>

#include "common/util/status.h"

namespace perch::envelope {

class StreamFile {
 public:
  /// Opens PATH.tmp for writing; check status() before writing.
  explicit StreamFile(std::string path);
  ~StreamFile();
  StreamFile(const StreamFile&) = delete;
  StreamFile& operator=(const StreamFile&) = delete;

  /// Ok, or the first error (open or write), naming the path.
  const Status& status() const { return status_; }
  /// Appends bytes (no-op after an error).
  void Write(std::string_view text);
  /// Flushes, fsyncs and renames PATH.tmp over PATH; the first error of the whole file.
  Status Commit();

 private:
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
  Status status_;
};

}  // namespace perch::envelope
