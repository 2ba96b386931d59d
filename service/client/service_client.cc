#include "service/client/service_client.h"

#include <chrono>

namespace perch::service {

StatusOr<std::unique_ptr<ServiceClient>> ServiceClient::Connect(const ClientOptions& options) {
  std::unique_ptr<ServiceClient> c(new ServiceClient());
  c->options_ = options;
  c->id_ = RandomId();
  BusOptions bo;
  bo.domain = options.domain;
  bo.config_xml = options.config_xml;
  bo.sender_id = c->id_;
  bo.subscriptions = {{Topic::kReplies, ""}};
  StatusOr<std::unique_ptr<Bus>> bus = CreateDdsBus(bo);
  if (!bus.ok()) return bus.status();
  c->bus_ = std::move(*bus);
  return c;
}

StatusOr<perch::v1::ClientReply> ServiceClient::Call(perch::v1::ClientRequest request) {
  if (!connected_) {
    if (!bus_->WaitForReader(Topic::kRequests, "", options_.connect_timeout_ms)) {
      return Status::Unavailable(
          "no coordinator answered on DDS domain " + std::to_string(options_.domain) + " within " +
          std::to_string(options_.connect_timeout_ms / 1000) +
          " s: is perch-coordinator running with the same --dds-config and --domain?");
    }
    connected_ = true;
  }
  request.set_client_id(id_);
  request.set_request_id(next_request_++);
  // Requests and replies are volatile; a request whose reply does not come back in 2 s is
  // sent again with the same id (the coordinator answers a repeated id from its cache, so
  // a repeated submit does not create a second sweep).
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.reply_timeout_ms);
  const auto start = std::chrono::steady_clock::now();
  auto resend = start;
  bool said_waiting = false;
  std::vector<Message> inbox;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto waited = std::chrono::duration_cast<std::chrono::milliseconds>(
                            std::chrono::steady_clock::now() - start)
                            .count();
    if (!said_waiting && options_.on_waiting && waited >= options_.waiting_after_ms) {
      said_waiting = true;
      options_.on_waiting(static_cast<int>(waited));
    }
    if (std::chrono::steady_clock::now() >= resend) {
      PERCH_RETURN_IF_ERROR(bus_->PublishMessage(Topic::kRequests, id_, request));
      resend = std::chrono::steady_clock::now() + std::chrono::seconds(2);
    }
    inbox.clear();
    PERCH_RETURN_IF_ERROR(bus_->Receive(&inbox, 100));
    for (const Message& m : inbox) {
      if (!m.alive || m.key != id_) continue;
      perch::v1::ClientReply reply;
      if (!reply.ParseFromString(m.payload) || reply.client_id() != id_ ||
          reply.request_id() != request.request_id()) {
        continue;
      }
      if (!reply.ok()) return Status::FailedPrecondition(reply.error());
      return reply;
    }
  }
  return Status::Unavailable("the coordinator did not reply within " +
                             std::to_string(options_.reply_timeout_ms / 1000) + " s");
}

}  // namespace perch::service
