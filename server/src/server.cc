// Server assembly: database, migrations, gRPC services, shutdown.
#include "roar/server/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/grpcpp.h>
#include <grpcpp/health_check_service_interface.h>

#include "absl/strings/str_cat.h"
#include "roar/common/log.h"
#include "roar/common/status.h"
#include "roar/server/embedded_postgres.h"
#include "roar/server/migrations.h"

namespace roar::server {

struct Server::Impl {
  ServerOptions options;
  std::unique_ptr<EmbeddedPostgres> pg;
  std::string conninfo;
  std::unique_ptr<grpc::Server> grpc_server;
  int port = 0;
  bool stopped = false;
};

const char* Version() { return "0.1.0"; }

absl::StatusOr<std::unique_ptr<Server>> Server::Start(ServerOptions options) {
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  ServerOptions& opt = impl->options;
  if (opt.db.empty()) {
    EmbeddedPostgresOptions pg;
    pg.data_dir = opt.data_dir.empty() ? DefaultDataDir() : opt.data_dir;
    pg.durable = opt.durable;
    pg.template_dir = opt.pg_template_dir;
    ROAR_ASSIGN_OR_RETURN(impl->pg, EmbeddedPostgres::Start(std::move(pg)));
    impl->conninfo = impl->pg->conninfo();
    log::Info("embedded_postgres_started")
        .Kv("data_dir", impl->pg->data_dir().string())
        .Kv("socket_dir", impl->pg->socket_dir())
        .Kv("pid", impl->pg->pid());
  } else {
    impl->conninfo = opt.db;
  }
  ROAR_ASSIGN_OR_RETURN(MigrationReport report, ApplyMigrations(impl->conninfo));
  ROAR_RETURN_IF_ERROR(ConfigureSite(impl->conninfo, opt.site));

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  // gRPC sets SO_REUSEPORT by default: a second server on a taken port would
  // silently share it. One server per address.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  builder.AddListeningPort(opt.listen, grpc::InsecureServerCredentials(), &impl->port);
  impl->grpc_server = builder.BuildAndStart();
  if (impl->grpc_server == nullptr || impl->port == 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on '", opt.listen, "' (address in use or invalid)"));
  }
  impl->grpc_server->GetHealthCheckService()->SetServingStatus(true);
  log::Info("server_started")
      .Kv("version", Version())
      .Kv("listen", opt.listen)
      .Kv("port", impl->port)
      .Kv("site", opt.site)
      .Kv("schema_version", report.version)
      .Kv("grpc", grpc::Version())
      .Kv("database", impl->pg ? "embedded" : "external");
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Server::~Server() { Shutdown(); }

void Server::Shutdown(std::chrono::milliseconds grace) {
  if (impl_->stopped) return;
  impl_->stopped = true;
  impl_->grpc_server->GetHealthCheckService()->SetServingStatus(false);
  impl_->grpc_server->Shutdown(std::chrono::system_clock::now() + grace);
  impl_->grpc_server->Wait();
  if (impl_->pg) {
    if (absl::Status s = impl_->pg->Stop(); !s.ok()) {
      log::Warning("embedded_postgres_stop").Kv("error", s.message());
    }
    impl_->pg.reset();
  }
  log::Info("server_stopped").Kv("port", impl_->port);
}

int Server::port() const { return impl_->port; }
std::string Server::address() const { return absl::StrCat("127.0.0.1:", impl_->port); }
const std::string& Server::db_conninfo() const { return impl_->conninfo; }
EmbeddedPostgres* Server::embedded_postgres() { return impl_->pg.get(); }
const ServerOptions& Server::options() const { return impl_->options; }

}  // namespace roar::server
