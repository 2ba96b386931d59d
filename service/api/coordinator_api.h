// perch-coordinator's REST API server (--api-port): options, token, TLS, the listening
// thread, and the hook its loop calls after every step. service/api/API.md.
#pragma once

#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <thread>

#include "service/api/coordinator_source.h"
#include "service/api/rest_api.h"

namespace perch::api {

struct CoordinatorApiFlags {
  int port = 0;  // 0: no API
  std::string address = "127.0.0.1";
  std::string token_file;  // default DB.api-token
  std::string cert, key;   // TLS
  size_t max_body_bytes = 1 << 20;
};

void AddCoordinatorApiFlags(CLI::App& app, CoordinatorApiFlags* flags);

class CoordinatorApi {
 public:
  /// Loads or makes the token (printing a new one once on stderr), binds the port and starts
  /// serving. Errors name the flag to fix.
  static StatusOr<std::unique_ptr<CoordinatorApi>> Start(const CoordinatorApiFlags& flags,
                                                         const std::string& db);
  ~CoordinatorApi();  // stops serving

  /// Call on the coordinator's thread after every Step().
  void Pump(service::Coordinator& coordinator) { source_->Pump(coordinator); }

 private:
  CoordinatorApi() = default;
  std::unique_ptr<CoordinatorSource> source_;
  std::unique_ptr<RestApi> rest_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
};

}  // namespace perch::api
