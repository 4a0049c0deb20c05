// Server assembly: database, migrations, store, read model, gRPC services,
// background executor, shutdown.
#include "roar/server/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/generic/async_generic_service.h>
#include <grpcpp/grpcpp.h>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/thread_pool.hpp>
#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "rpc/affordance_service.h"
#include "rpc/auth.h"
#include "db/change_feed.h"
#include "read/change_log.h"
#include "read/lexical_inference.h"
#include "rpc/knowledge_service.h"
#include "rpc/learner_service.h"
#include "learning/learning.h"
#include "rpc/metrics.h"
#include "read/read_model.h"
#include "roar/common/log.h"
#include "roar/common/status.h"
#include "roar/server/embedded_postgres.h"
#include "roar/server/migrations.h"
#include "db/sites.h"
#include "rpc/sites_service.h"
#include "db/store.h"
#include "db/duties.h"
#include "rpc/health_service.h"
#include "db/supervisor.h"
#include "rpc/token_service.h"

namespace roar::server {
namespace asio = boost::asio;

namespace {

std::string NewInstanceId() {
  std::random_device rd;
  std::mt19937_64 gen(
      (static_cast<uint64_t>(rd()) << 32) ^ rd() ^
      static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(gen()));
  return buf;
}

}  // namespace

struct Server::Impl {
  ServerOptions options;
  std::unique_ptr<EmbeddedPostgres> pg;
  std::string conninfo;

  // Background executor: the change feed (and later training) runs here.
  asio::io_context io;
  std::unique_ptr<asio::executor_work_guard<asio::io_context::executor_type>> work;
  std::vector<std::thread> io_threads;
  // Blocking database calls of RPCs run here, never on gRPC threads.
  std::unique_ptr<asio::thread_pool> db_pool;

  std::unique_ptr<WriteFence> fence;  // outlives the store and the feed
  std::unique_ptr<Store> store;
  // Training runs on its own low-priority thread (see learning.h); declared
  // before the feed, which reports evidence to it.
  std::unique_ptr<Learning> learning;
  SnapshotHolder holder;
  std::unique_ptr<ChangeLog> log;
  std::unique_ptr<ChangeFeed> feed;
  // Bounds the open streams of both services below, which it outlives.
  std::unique_ptr<StreamBudget> streams;
  // Infers objects never observed (null: off); outlives the services.
  std::unique_ptr<LexicalInference> lexical;
  std::unique_ptr<AffordanceServiceImpl> affordances;
  std::unique_ptr<KnowledgeServiceImpl> knowledge;
  std::unique_ptr<SiteAdmin> site_admin;
  std::unique_ptr<SiteServiceImpl> sites;
  std::unique_ptr<LearnerServiceImpl> learner_service;
  std::unique_ptr<Authorizer> auth;
  std::unique_ptr<TokenAdmin> token_admin;
  std::unique_ptr<TokenRefresher> token_refresher;
  std::unique_ptr<TokenServiceImpl> tokens;
  std::unique_ptr<HealthServiceImpl> health;
  std::unique_ptr<grpc::CallbackGenericService> unknown_methods;
  std::unique_ptr<grpc::Server> grpc_server;
  // After grpc_server: destroyed first (its state callback reads the above).
  std::unique_ptr<Metrics> metrics;
  // Watches (and with an embedded cluster restarts) the database; stopped
  // before anything it reports to.
  std::unique_ptr<DatabaseSupervisor> supervisor;
  int port = 0;
  bool stopped = false;
  std::atomic<bool> draining{false};

  ~Impl() {
    // Also on a failed start: stop the executors before what they use.
    if (supervisor) supervisor->Stop();
    if (learning) learning->Stop();
    if (token_refresher) token_refresher->Stop();
    if (feed) feed->Stop();
    work.reset();
    io.stop();
    for (auto& t : io_threads) t.join();
    if (db_pool) db_pool->join();
  }
};

const char* Version() { return "0.2.0"; }

namespace {

// Removes gRPC's server reflection plugin from a builder.
class WithoutReflection : public grpc::ServerBuilderOption {
 public:
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    std::erase_if(*plugins, [](const std::unique_ptr<grpc::ServerBuilderPlugin>& p) {
      return dynamic_cast<grpc::reflection::ProtoServerReflectionPlugin*>(p.get()) != nullptr;
    });
  }
};

// The services that cannot answer without the database (every write, and
// the administration); AffordanceService answers from the read model.
constexpr const char* kDatabaseServices[] = {
    "roar.v1.KnowledgeService", "roar.v1.LearnerService", "roar.v1.SiteService",
    "roar.v1.TokenService"};
constexpr const char* kReadServices[] = {"roar.v1.AffordanceService"};
// Every call to a method the server does not serve: UNIMPLEMENTED naming the
// method (gRPC's own answer has no message). Its reactor lives on the heap
// for the call alone.
class UnknownMethods final : public grpc::CallbackGenericService {
 public:
  // `delegate` (may be null) answers them instead (ServerOptions::generic_service).
  explicit UnknownMethods(grpc::CallbackGenericService* delegate) : delegate_(delegate) {}
  grpc::ServerGenericBidiReactor* CreateReactor(grpc::GenericCallbackServerContext* ctx) override {
    if (delegate_ != nullptr) return delegate_->CreateReactor(ctx);
    class Refusal final : public grpc::ServerGenericBidiReactor {
     public:
      explicit Refusal(const std::string& method) {
        Finish(grpc::Status(grpc::StatusCode::UNIMPLEMENTED,
                            "unknown method '" + method.substr(0, 200) +
                                "': this server serves roar.v1 (AffordanceService, "
                                "KnowledgeService, LearnerService, SiteService, TokenService) "
                                "and grpc.health.v1.Health"));
      }
      void OnDone() override { delete this; }
    };
    return new Refusal(ctx->method());
  }

 private:
  grpc::CallbackGenericService* delegate_;
};

// Per-connection bounds (README, "Limits").
constexpr int kMaxCallsPerConnection = 256;
constexpr int kHandshakeTimeoutMs = 20000;
constexpr int kMaxConnectionIdleMs = 15 * 60 * 1000;

// Health of the server ("") and of each service: reads serve whenever the
// server does; the database's services only while the database is up.
void SetHealth(HealthServiceImpl& health, bool serving, bool database_up) {
  health.Set("", serving);
  for (const char* name : kReadServices) health.Set(name, serving);
  for (const char* name : kDatabaseServices) health.Set(name, serving && database_up);
}

// The listening credentials: TLS (optionally mutual) or plaintext.
absl::StatusOr<std::shared_ptr<grpc::ServerCredentials>> ListenCredentials(
    const ServerOptions& opt) {
  ROAR_ASSIGN_OR_RETURN(TlsFiles files, ReadTlsFiles(opt));
  if (files.cert_chain.empty()) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions ssl;
  grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
  pair.private_key = std::move(files.private_key);
  pair.cert_chain = std::move(files.cert_chain);
  ssl.pem_key_cert_pairs.push_back(std::move(pair));
  if (!files.client_ca.empty()) {
    ssl.pem_root_certs = std::move(files.client_ca);
    ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
  }
  return grpc::SslServerCredentials(ssl);
}

// With tokens checked and no admin token file yet: a new admin token whose
// secret goes to the file (0600). Any earlier bootstrap token is revoked.
absl::Status BootstrapAdminToken(TokenAdmin& admin, const std::filesystem::path& file) {
  std::error_code ec;
  if (file.empty() || std::filesystem::exists(file, ec)) return absl::OkStatus();
  v1::RevokeTokenRequest revoke;
  revoke.set_name("bootstrap-admin");
  (void)admin.Revoke(revoke);  // NOT_FOUND when there was none
  v1::CreateTokenRequest create;
  create.set_role(v1::TOKEN_ROLE_ADMIN);
  create.set_name("bootstrap-admin");
  ROAR_ASSIGN_OR_RETURN(v1::CreateTokenResponse made, admin.Create(create));
  int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) {
    return absl::InvalidArgumentError(absl::StrCat("--admin-token-file: cannot create '",
                                                   file.string(), "': ", std::strerror(errno)));
  }
  std::string line = made.secret() + "\n";
  bool written = ::write(fd, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  ::close(fd);
  if (!written) return absl::InternalError(absl::StrCat("cannot write '", file.string(), "'"));
  log::Info("admin_token_created").Kv("file", file.string()).Kv("name", "bootstrap-admin");
  return absl::OkStatus();
}

}  // namespace

namespace {

// The lexicon of the options (README "Objects ROAR has never observed"):
// null when off, and when auto finds no WordNet (a log line says why); an
// error naming the flag when wordnet cannot be read.
absl::StatusOr<std::unique_ptr<LexicalInference>> OpenLexicon(const ServerOptions& opt) {
  const LexiconOptions& lex = opt.lexicon;
  if (opt.known_only || lex.mode == LexiconMode::kOff) {
    log::Info("lexicon_off").Kv("reason", opt.known_only ? "--known-only" : "--lexicon off");
    return nullptr;
  }
  auto lexical = LexicalInference::Open({.dir = lex.dir.string(),
                                         .neighbours = lex.neighbours,
                                         .min_similarity = lex.min_similarity});
  if (!lexical.ok()) {
    if (lex.mode == LexiconMode::kWordNet) {
      return absl::Status(lexical.status().code(),
                          absl::StrCat("--lexicon wordnet: ", lexical.status().message(),
                                       " (install the package wordnet-base, or name the "
                                       "directory of its files with --lexicon-dir)"));
    }
    log::Info("lexicon_off").Kv("reason", lexical.status().message());
    return nullptr;
  }
  log::Info("lexicon_loaded")
      .Kv("lexicon", "wordnet")
      .Kv("dir", (*lexical)->dir())
      .Kv("senses", (*lexical)->senses())
      .Kv("neighbours", lex.neighbours)
      .Kv("min_similarity", lex.min_similarity);
  return lexical;
}

}  // namespace

absl::StatusOr<std::unique_ptr<Server>> Server::Start(ServerOptions options) {
  // Abseil's mutex deadlock detection (gRPC's mutexes are Abseil's) records a
  // graph on every lock; the server's lock order is fixed and tested, so the
  // per-call bookkeeping is not worth its cost.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  auto impl = std::make_unique<Impl>();
  impl->options = std::move(options);
  ServerOptions& opt = impl->options;
  if (opt.db_connections == 0)
    return absl::InvalidArgumentError("db_connections must be at least 1");
  // Before any database work: bad TLS files stop the start at once.
  ROAR_ASSIGN_OR_RETURN(auto credentials, ListenCredentials(opt));
  // So does a lexicon asked for that cannot be read.
  ROAR_ASSIGN_OR_RETURN(impl->lexical, OpenLexicon(opt));
  if (opt.db.empty()) {
    EmbeddedPostgresOptions pg;
    pg.data_dir = opt.data_dir.empty() ? DefaultDataDir() : opt.data_dir;
    pg.durable = opt.durable;
    pg.template_dir = opt.pg_template_dir;
    pg.tcp_port = opt.pg_port;
    pg.listen_addresses = opt.pg_listen;
    if (opt.pg_port > 0 && opt.pg_listen != "127.0.0.1" && opt.pg_listen != "localhost") {
      // Peers on other hosts connect as the replication role, by password.
      pg.hba_lines = {"host roar roar_replication 0.0.0.0/0 scram-sha-256",
                      "host roar roar_replication ::/0 scram-sha-256"};
    }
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
  ROAR_RETURN_IF_ERROR(EnsureReplicationRole(impl->conninfo, opt.replication_password));
  // Each duty logs in as its own role (duties.h): always on the embedded
  // cluster, with --db when asked for.
  const bool per_duty = impl->pg != nullptr || opt.db_duty_logins;
  ROAR_ASSIGN_OR_RETURN(const DutyConnections duties,
                        DutyConnectionsFor(impl->conninfo, per_duty));
  if (per_duty) ROAR_RETURN_IF_ERROR(EnsureDutyLogins(duties));

  const std::string instance = NewInstanceId();
  impl->fence = std::make_unique<WriteFence>(instance);
  impl->store = std::make_unique<Store>(
      duties.writer, StoreOptions{.connections = opt.db_connections,
                                  .max_batch = opt.max_batch,
                                  .admin_conninfo = duties.admin,
                                  .fence = impl->fence.get(),
                                  .write_retry = opt.write_retry});
  impl->db_pool = std::make_unique<asio::thread_pool>(opt.db_connections);
  impl->log = std::make_unique<ChangeLog>(opt.change_log_capacity, instance);
  impl->work = std::make_unique<asio::executor_work_guard<asio::io_context::executor_type>>(
      impl->io.get_executor());
  // Training uses the lexicon the server serves with.
  opt.learning.lexicon = impl->lexical != nullptr;
  opt.learning.lexicon_dir = opt.lexicon.dir;
  impl->learning =
      std::make_unique<Learning>(duties.admin, opt.learning, impl->log->instance());
  ROAR_RETURN_IF_ERROR(impl->learning->Start());
  ChangeFeedOptions feed_options;
  feed_options.on_evidence = [learning = impl->learning.get()](size_t n) {
    learning->OnEvidence(n);
  };
  feed_options.fence = impl->fence.get();
  feed_options.full_rebuild = opt.read_model_full_rebuild;
  impl->feed = std::make_unique<ChangeFeed>(impl->io, duties.reader, &impl->holder,
                                            impl->log.get(), feed_options);
  ROAR_RETURN_IF_ERROR(impl->feed->Start());
  impl->io_threads.emplace_back([io = &impl->io] { io->run(); });

  impl->auth = std::make_unique<Authorizer>(opt.auth);
  impl->token_admin = std::make_unique<TokenAdmin>(duties.admin);
  if (opt.auth != AuthMode::kOff) {
    ROAR_RETURN_IF_ERROR(BootstrapAdminToken(*impl->token_admin, opt.admin_token_file));
    impl->token_refresher = std::make_unique<TokenRefresher>(
        duties.admin, impl->token_admin.get(),
        [auth = impl->auth.get()](absl::flat_hash_map<std::string, TokenInfo> tokens) {
          auth->Replace(std::move(tokens));
        });
    ROAR_RETURN_IF_ERROR(impl->token_refresher->LoadNow());
    impl->token_refresher->Start();
  }
  const Authorizer* auth = impl->auth.get();
  impl->streams = std::make_unique<StreamBudget>(opt.max_streams);
  impl->affordances = std::make_unique<AffordanceServiceImpl>(
      &impl->holder, impl->log.get(), QueryLimits{.max_batch = opt.max_batch}, auth,
      impl->streams.get(), impl->lexical.get());
  impl->knowledge =
      std::make_unique<KnowledgeServiceImpl>(impl->store.get(), impl->db_pool.get(), auth);
  impl->site_admin = std::make_unique<SiteAdmin>(impl->conninfo, opt.site,
                                                 impl->pg ? impl->pg->log_file() : opt.pg_log);
  impl->site_admin->StartWatcher();
  impl->sites =
      std::make_unique<SiteServiceImpl>(impl->site_admin.get(), impl->db_pool.get(), auth);
  impl->learner_service =
      std::make_unique<LearnerServiceImpl>(impl->learning.get(), impl->db_pool.get(), auth);
  impl->tokens = std::make_unique<TokenServiceImpl>(
      impl->token_admin.get(), impl->token_refresher.get(), impl->db_pool.get(), auth);

  if (!opt.metrics_listen.empty()) {
    Impl* self = impl.get();
    ROAR_ASSIGN_OR_RETURN(impl->metrics, Metrics::Start(opt.metrics_listen, [self] {
      ServerState state;
      auto snapshot = self->holder.Get();
      state.revision = snapshot->revision;
      state.objects = snapshot->size();
      state.active_model_version = snapshot->model_version;
      state.snapshot_age_seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - self->holder.set_at())
              .count();
      state.read_model_connected = self->feed && self->feed->connected();
      if (self->supervisor) {
        state.database_up = self->supervisor->up();
        state.database_outages = self->supervisor->outages();
        state.embedded_postgres_restarts = self->supervisor->restarts();
      }
      state.observe_retries = self->store->write_retries();
      state.observe_unserved = self->fence->timeouts();
      state.observe_served = self->fence->served_latency();
      const Learning::JobCounts jobs = self->learning->Jobs();
      state.jobs = {{"queued", static_cast<double>(jobs.queued)},
                    {"running", static_cast<double>(jobs.running)}};
      auto sites = self->site_admin->List(std::chrono::system_clock::now() +
                                          std::chrono::seconds(2));
      if (sites.ok()) {
        for (const auto& site : sites->sites()) {
          state.peers.push_back(ServerState::Peer{
              .name = site.name(),
              .lag_bytes = static_cast<double>(site.lag_bytes()),
              .lag_seconds = site.seconds_since_last_message(),
              .enabled = site.enabled(),
              .stopped = site.state() == "stopped"});
        }
        state.predicate_conflicts = sites->conflicts_size();
      }
      return state;
    }));
  }
  // grpc.health.v1 is the server's own (health_service.h), not gRPC's default.
  grpc::EnableDefaultHealthCheckService(false);
  impl->health = std::make_unique<HealthServiceImpl>(impl->streams.get());
  SetHealth(*impl->health, true, true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  // gRPC sets SO_REUSEPORT by default: a second server on a taken port would
  // silently share it. One server per address.
  builder.AddChannelArgument(GRPC_ARG_ALLOW_REUSEPORT, 0);
  // What one caller can hold (README, "Limits"): calls in flight on one
  // connection (more wait at the client), how long a connection may take to
  // finish its handshake, and how long an idle one is kept.
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, kMaxCallsPerConnection);
  builder.AddChannelArgument(GRPC_ARG_SERVER_HANDSHAKE_TIMEOUT_MS, kHandshakeTimeoutMs);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONNECTION_IDLE_MS, kMaxConnectionIdleMs);
  builder.AddListeningPort(opt.listen, credentials, &impl->port);
  // Reflection describes the whole API to anyone who asks: not offered under
  // --auth all. (gRPC adds its plugin to every builder of the process.)
  if (opt.auth == AuthMode::kAll) builder.SetOption(std::make_unique<WithoutReflection>());
  builder.RegisterService(impl->affordances.get());
  builder.RegisterService(impl->knowledge.get());
  builder.RegisterService(impl->sites.get());
  builder.RegisterService(impl->learner_service.get());
  builder.RegisterService(impl->tokens.get());
  builder.RegisterService(impl->health.get());
  impl->unknown_methods = std::make_unique<UnknownMethods>(opt.generic_service);
  builder.RegisterCallbackGenericService(impl->unknown_methods.get());
  if (impl->metrics) {
    std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> creators;
    ROAR_ASSIGN_OR_RETURN(
        auto factory,
        impl->metrics->InterceptorFactory(
            {v1::AffordanceService::service_full_name(), v1::KnowledgeService::service_full_name(),
             v1::SiteService::service_full_name(), v1::LearnerService::service_full_name(),
             v1::TokenService::service_full_name()}));
    creators.push_back(std::move(factory));
    builder.experimental().SetInterceptorCreators(std::move(creators));
  }
  impl->grpc_server = builder.BuildAndStart();
  if (impl->grpc_server == nullptr || impl->port == 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on '", opt.listen, "' (address in use or invalid)"));
  }
  {
    Impl* self = impl.get();
    impl->supervisor = std::make_unique<DatabaseSupervisor>(
        impl->conninfo, impl->pg.get(), [self](bool up) {
          if (!self->draining) SetHealth(*self->health, true, up);
        });
    impl->supervisor->Start();
  }
  log::Info("server_started")
      .Kv("version", Version())
      .Kv("listen", opt.listen)
      .Kv("port", impl->port)
      .Kv("site", opt.site)
      .Kv("schema_version", report.version)
      .Kv("objects", impl->holder.Get()->size())
      .Kv("lexicon", impl->lexical ? "wordnet" : "off")
      .Kv("instance", impl->log->instance())
      .Kv("grpc", grpc::Version())
      .Kv("database", impl->pg ? "embedded" : "external")
      .Kv("tls", opt.tls_cert.empty() ? "off" : (opt.tls_client_ca.empty() ? "on" : "mutual"))
      .Kv("auth", AuthModeName(opt.auth))
      .Kv("metrics_port", impl->metrics ? impl->metrics->port() : 0)
      .Kv("pg_port", impl->pg ? impl->pg->port() : 0);
  return std::unique_ptr<Server>(new Server(std::move(impl)));
}

Server::Server(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

Server::~Server() { Shutdown(); }

void Server::Shutdown(std::chrono::milliseconds grace, std::chrono::milliseconds notice) {
  if (impl_->stopped) return;
  impl_->stopped = true;
  impl_->draining = true;
  SetHealth(*impl_->health, false, false);
  if (notice.count() > 0) {
    log::Info("server_draining").Kv("notice_ms", notice.count()).Kv("grace_ms", grace.count());
    std::this_thread::sleep_for(notice);  // calls are still accepted meanwhile
  }
  // Streams are told to end, so that the drain lasts as long as the unary
  // calls in flight, not until the deadline.
  impl_->health->CloseStreams();
  impl_->affordances->CloseStreams();
  impl_->grpc_server->Shutdown(std::chrono::system_clock::now() + grace);
  impl_->grpc_server->Wait();
  impl_->learning->Stop();
  impl_->metrics.reset();
  if (impl_->token_refresher) impl_->token_refresher->Stop();
  impl_->feed->Stop();
  impl_->work.reset();
  impl_->io.stop();
  for (auto& t : impl_->io_threads) t.join();
  impl_->io_threads.clear();
  impl_->db_pool->join();
  impl_->feed.reset();
  impl_->store.reset();
  impl_->site_admin->StopWatcher();
  impl_->supervisor->Stop();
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
uint64_t Server::revision() const { return impl_->holder.Get()->revision; }
int Server::metrics_port() const { return impl_->metrics ? impl_->metrics->port() : 0; }
bool Server::read_model_connected() const { return impl_->feed && impl_->feed->connected(); }
LatencyHistogram Server::write_served_latency() const { return impl_->fence->served_latency(); }

}  // namespace roar::server
