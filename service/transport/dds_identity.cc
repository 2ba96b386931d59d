// Reads the identity certificate's common name with OpenSSL (libcrypto, the library Cyclone's
// security plugins use too).
#include "service/transport/dds_identity.h"

#include <openssl/bio.h>
#include <openssl/objects.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <memory>

#include "service/transport/bus.h"

namespace perch::service {
namespace {

// The text of the first <tag>...</tag> in `xml` ("" if absent), whitespace trimmed.
std::string ElementText(const std::string& xml, const std::string& tag) {
  const size_t open = xml.find("<" + tag + ">");
  if (open == std::string::npos) return "";
  const size_t begin = open + tag.size() + 2;
  const size_t end = xml.find("</" + tag + ">", begin);
  if (end == std::string::npos) return "";
  std::string v = xml.substr(begin, end - begin);
  const size_t a = v.find_first_not_of(" \t\r\n");
  const size_t b = v.find_last_not_of(" \t\r\n");
  return a == std::string::npos ? "" : v.substr(a, b - a + 1);
}

// The CN of the PEM certificate in `bio`; `what` names it in errors.
StatusOr<std::string> CommonName(BIO* bio, const std::string& what) {
  std::unique_ptr<X509, decltype(&X509_free)> cert(
      PEM_read_bio_X509(bio, nullptr, nullptr, nullptr), X509_free);
  if (!cert) return Status::InvalidArgument(what + ": not a PEM certificate");
  char cn[256] = {};
  if (X509_NAME_get_text_by_NID(X509_get_subject_name(cert.get()), NID_commonName, cn,
                                sizeof(cn)) <= 0) {
    return Status::InvalidArgument(what + ": the certificate's subject has no CN");
  }
  if (!ValidIdentityName(cn)) {
    return Status::InvalidArgument(what + ": CN '" + cn +
                                   "': Perch names partitions after it, so it must be letters, "
                                   "digits, '.', '_', '-' (make-lab-pki.sh issues such)");
  }
  return std::string(cn);
}

}  // namespace

StatusOr<std::string> SecurityIdentityName(const std::string& config_xml) {
  if (config_xml.find("<Security>") == std::string::npos) return std::string();
  const std::string uri = ElementText(config_xml, "IdentityCertificate");
  if (uri.rfind("file:", 0) == 0) {
    const std::string path = uri.substr(5);
    std::unique_ptr<BIO, decltype(&BIO_free)> bio(BIO_new_file(path.c_str(), "r"), BIO_free);
    if (!bio) return Status::NotFound(path + ": cannot read the identity certificate");
    return CommonName(bio.get(), path);
  }
  if (uri.rfind("data:,", 0) == 0) {
    const std::string pem = uri.substr(6);
    std::unique_ptr<BIO, decltype(&BIO_free)> bio(
        BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())), BIO_free);
    return CommonName(bio.get(), "IdentityCertificate data:");
  }
  return Status::InvalidArgument(
      "the Cyclone configuration's <IdentityCertificate> is '" + uri +
      "': Perch reads the worker's identity from file: and data:, URIs only");
}

}  // namespace perch::service
