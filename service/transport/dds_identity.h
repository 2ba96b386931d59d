// The DDS Security identity of this process: the common name of the certificate its Cyclone
// configuration names (<Security><Authentication><IdentityCertificate>). A worker names its
// partitions after it, and the lab's permissions grant each identity only its own
// (deploy/security/README.md, service/PROTOCOL.md "Partitions").
#pragma once

#include <string>

#include "common/util/status.h"

namespace perch::service {

/// The common name (CN) of the identity certificate configured in `config_xml` (a
/// "file:PATH" or "data:,PEM" URI, as Cyclone takes them); "" when the configuration has no
/// DDS Security. Fails naming the file when it cannot be read or parsed, or when the CN is
/// not a valid identity name (ValidIdentityName).
StatusOr<std::string> SecurityIdentityName(const std::string& config_xml);

}  // namespace perch::service
