#include "service/api/coordinator_api.h"

#include <spdlog/spdlog.h>

#include <cstdio>

#include "service/api/api_token.h"

namespace perch::api {

void AddCoordinatorApiFlags(CLI::App& app, CoordinatorApiFlags* f) {
  app.add_option("--api-port", f->port,
                 "serve the REST API and dashboard on this port (0: off; service/api/API.md)")
      ->capture_default_str();
  app.add_option("--api-address", f->address,
                 "address of the REST API (127.0.0.1: this machine only; see "
                 "deploy/security/README.md before widening it)")
      ->capture_default_str();
  app.add_option("--api-token-file", f->token_file,
                 "bearer token for submit/cancel over the API (made mode 0600 at first start; "
                 "default DB.api-token)");
  app.add_option("--api-cert", f->cert, "TLS certificate (PEM) for the API: serve HTTPS");
  app.add_option("--api-key", f->key, "TLS private key (PEM) of --api-cert");
  app.add_option("--api-max-body", f->max_body_bytes, "largest request body accepted, bytes")
      ->capture_default_str();
}

StatusOr<std::unique_ptr<CoordinatorApi>> CoordinatorApi::Start(const CoordinatorApiFlags& flags,
                                                                const std::string& db) {
  std::unique_ptr<CoordinatorApi> api(new CoordinatorApi());
  const std::string token_file = flags.token_file.empty() ? DefaultTokenPath(db) : flags.token_file;
  bool created = false;
  auto token = LoadOrCreateToken(token_file, &created);
  if (!token.ok()) return token.status().WithContext("--api-token-file");
  if (created) {
    // Printed once: afterwards it is only in the file.
    std::fprintf(stderr,
                 "perch-coordinator: new REST API token (shown once; stored mode 0600 in %s):\n"
                 "  %s\n",
                 token_file.c_str(), token->c_str());
  }
  auto source = CoordinatorSource::Open(db);
  if (!source.ok()) return source.status();
  api->source_ = std::move(*source);
  auto server = MakeHttpServer(flags.cert, flags.key);
  if (!server.ok()) return server.status();
  api->server_ = std::move(*server);
  ApiOptions options;
  options.token = *token;
  options.max_body_bytes = flags.max_body_bytes;
  api->rest_ = std::make_unique<RestApi>(api->source_.get(), options);
  api->rest_->Register(*api->server_);
  if (!api->server_->bind_to_port(flags.address.c_str(), flags.port)) {
    return Status::Unavailable("--api-port: cannot listen on " + flags.address + ":" +
                               std::to_string(flags.port) + " (in use?)");
  }
  api->thread_ = std::thread([s = api->server_.get()] { s->listen_after_bind(); });
  spdlog::info("REST API and dashboard on {}://{}:{}/", flags.cert.empty() ? "http" : "https",
               flags.address, flags.port);
  return api;
}

CoordinatorApi::~CoordinatorApi() {
  if (rest_) rest_->Stop();
  if (source_) source_->Shutdown();
  if (server_) server_->stop();
  if (thread_.joinable()) thread_.join();
}

}  // namespace perch::api
