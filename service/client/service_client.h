// A client of the coordinator: request/reply over the DDS bus (PROTOCOL.md, "clients").
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "common/util/status.h"
#include "perch/v1/service.pb.h"
#include "service/transport/bus.h"

namespace perch::service {

struct ClientOptions {
  uint32_t domain = 0;
  std::string config_xml;
  int connect_timeout_ms = 8000;  // to find a coordinator
  int reply_timeout_ms = 15000;   // for each reply
  /// Called once per request that has had no reply for `waiting_after_ms` (a coordinator
  /// that is down or restarting), with the time waited so far; the request keeps being sent.
  std::function<void(int waited_ms)> on_waiting;
  int waiting_after_ms = 3000;
};

class ServiceClient {
 public:
  static StatusOr<std::unique_ptr<ServiceClient>> Connect(const ClientOptions& options);

  /// Sends `request` (its body set; ids are filled in) and waits for the reply. A reply
  /// with ok = false becomes an error Status carrying the coordinator's message.
  StatusOr<perch::v1::ClientReply> Call(perch::v1::ClientRequest request);

 private:
  ClientOptions options_;
  uint64_t id_ = 0;
  uint64_t next_request_ = 1;
  std::unique_ptr<Bus> bus_;
  bool connected_ = false;
};

}  // namespace perch::service
