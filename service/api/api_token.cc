#include "service/api/api_token.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

namespace perch::api {

std::string DefaultTokenPath(const std::string& db) { return db + ".api-token"; }

StatusOr<std::string> LoadOrCreateToken(const std::string& path, bool* created) {
  *created = false;
  for (int attempt = 0; attempt < 2; ++attempt) {
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) {
      if ((st.st_mode & 077) != 0) {
        return Status::InvalidArgument(path +
                                       ": the API token file is readable by others; chmod 600 it "
                                       "(or delete it: a new token is made at the next start)");
      }
      std::ifstream in(path);
      std::string token;
      std::getline(in, token);
      while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back())))
        token.pop_back();
      if (token.size() < 16) {
        return Status::InvalidArgument(path +
                                       ": the API token file holds no token of at least 16 "
                                       "characters; delete it to have one made");
      }
      return token;
    }
    unsigned char bytes[32];
    const int rnd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    if (rnd < 0 || ::read(rnd, bytes, sizeof bytes) != static_cast<ssize_t>(sizeof bytes)) {
      if (rnd >= 0) ::close(rnd);
      return Status::IoError("cannot read /dev/urandom for the API token");
    }
    ::close(rnd);
    static const char* kHex = "0123456789abcdef";
    std::string token;
    for (unsigned char b : bytes) {
      token += kHex[b >> 4];
      token += kHex[b & 15];
    }
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) {
      if (errno == EEXIST) continue;  // made by someone else meanwhile: read that one
      return Status::IoError(path + ": cannot create the API token file (" + std::strerror(errno) +
                             "); give --api-token-file a writable place");
    }
    const std::string line = token + "\n";
    const bool ok = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
    ::fsync(fd);
    ::close(fd);
    if (!ok) {
      ::unlink(path.c_str());
      return Status::IoError(path + ": cannot write the API token file");
    }
    *created = true;
    return token;
  }
  return Status::IoError(path + ": cannot read or create the API token file");
}

bool BearerMatches(const std::string& header, const std::string& token) {
  const std::string prefix = "Bearer ";
  if (token.empty() || header.size() != prefix.size() + token.size() ||
      header.compare(0, prefix.size(), prefix) != 0) {
    return false;
  }
  unsigned char diff = 0;
  for (size_t i = 0; i < token.size(); ++i) {
    diff |= static_cast<unsigned char>(header[prefix.size() + i] ^ token[i]);
  }
  return diff == 0;
}

}  // namespace perch::api
