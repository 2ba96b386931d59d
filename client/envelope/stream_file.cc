#include "client/envelope/stream_file.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "common/util/atomic_file.h"

namespace perch::envelope {

StreamFile::StreamFile(std::string path) : path_(std::move(path)), tmp_(path_ + ".tmp") {
  f_ = std::fopen(tmp_.c_str(), "wb");
  if (!f_) {
    status_ = Status::IoError(path_ + ": cannot write (" + std::strerror(errno) + ")");
    return;
  }
  std::setvbuf(f_, nullptr, _IOFBF, 1 << 20);
}

StreamFile::~StreamFile() {
  if (f_) {
    std::fclose(f_);
    std::remove(tmp_.c_str());
  }
}

void StreamFile::Write(std::string_view text) {
  if (!status_.ok() || text.empty()) return;
  if (std::fwrite(text.data(), 1, text.size(), f_) != text.size()) {
    status_ = Status::IoError(path_ + ": write failed (" + std::strerror(errno) + ")");
  }
}

Status StreamFile::Commit() {
  if (!f_) return status_;
  if (status_.ok() && (std::fflush(f_) != 0 || ::fsync(fileno(f_)) != 0)) {
    status_ = Status::IoError(path_ + ": write failed (" + std::strerror(errno) + ")");
  }
  std::fclose(f_);
  f_ = nullptr;
  if (!status_.ok()) {
    std::remove(tmp_.c_str());
    return status_;
  }
  return RenameIntoPlace(tmp_, path_);
}

}  // namespace perch::envelope
