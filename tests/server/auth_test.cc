// Tests of TLS and bearer tokens through the real server: certificates made
// by openssl in the test, tokens of each role against each kind of call,
// revocation, tokens made in SQL, and the roar CLI with a token file.
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <sys/stat.h>

#include <fstream>
#include <future>

#include "roar/client/client.h"
#include "roar/server/server.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::CliBinary;
using roar::testing::FreshDatabase;
using roar::testing::OneObservation;
using roar::testing::Psql;
using roar::testing::RunCommand;
using roar::testing::ServerBinary;
using roar::testing::ServerProcess;
using roar::testing::ServerOptionsFor;
using roar::testing::TempDir;
using roar::testing::WaitFor;

std::string ReadFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

Client ClientWith(const Server& server, const std::string& token) {
  return Client(ClientOptions{.address = server.address(), .max_attempts = 1, .token = token});
}

absl::StatusCode ObserveCode(Client& c, const std::string& object = "knife") {
  return c.Observe(OneObservation(object)).status().code();
}

absl::StatusCode ReadCode(Client& c) {
  v1::ScoreRelationsRequest req;
  auto* cell = req.add_cells();
  cell->set_object("knife");
  cell->set_action("cut");
  cell->set_role("with");
  return c.ScoreRelations(req).status().code();
}

struct AuthServer {
  TempDir dir;
  std::string conninfo = FreshDatabase();
  std::unique_ptr<Server> server;
  std::string admin;
  explicit AuthServer(AuthMode mode) {
    auto options = ServerOptionsFor(conninfo);
    options.auth = mode;
    options.admin_token_file = dir.path() / "admin.token";
    auto started = Server::Start(options);
    EXPECT_TRUE(started.ok()) << started.status();
    if (started.ok()) server = std::move(*started);
    std::string text = ReadFile(dir.path() / "admin.token");
    admin = text.substr(0, text.find('\n'));
  }
  std::string Create(v1::TokenRole role, const std::string& name) {
    Client c = ClientWith(*server, admin);
    v1::CreateTokenRequest req;
    req.set_role(role);
    req.set_name(name);
    auto r = c.CreateToken(req);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? r->secret() : "";
  }
};

TEST(Tokens, EachRoleMayDoWhatItsRoleAllowsAndNoMore) {
  AuthServer s(AuthMode::kWrites);
  ASSERT_NE(s.server, nullptr);
  // The bootstrap admin token: written once, readable by its owner only.
  struct stat st {};
  ASSERT_EQ(::stat((s.dir.path() / "admin.token").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600);
  EXPECT_TRUE(s.admin.starts_with("roar_")) << s.admin;

  std::string reader = s.Create(v1::TOKEN_ROLE_READER, "dashboard");
  std::string writer = s.Create(v1::TOKEN_ROLE_WRITER, "robot-1");
  ASSERT_FALSE(reader.empty());
  ASSERT_FALSE(writer.empty());
  EXPECT_NE(reader, writer);

  Client none = ClientWith(*s.server, "");
  Client as_reader = ClientWith(*s.server, reader);
  Client as_writer = ClientWith(*s.server, writer);
  Client as_admin = ClientWith(*s.server, s.admin);
  Client wrong = ClientWith(*s.server, "roar_not-a-token");

  // Writes: a token of role writer or admin.
  EXPECT_EQ(ObserveCode(none), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(ObserveCode(wrong), absl::StatusCode::kUnauthenticated);
  auto denied = as_reader.Observe(OneObservation("knife"));
  EXPECT_EQ(denied.status().code(), absl::StatusCode::kPermissionDenied);
  EXPECT_NE(denied.status().message().find("token 'dashboard' has role reader"),
            std::string::npos)
      << denied.status();
  EXPECT_EQ(ObserveCode(as_writer), absl::StatusCode::kOk);
  EXPECT_EQ(ObserveCode(as_admin, "board"), absl::StatusCode::kOk);

  // Reads are open with --auth writes; a token given is still checked.
  EXPECT_EQ(ReadCode(none), absl::StatusCode::kOk);
  EXPECT_EQ(ReadCode(as_reader), absl::StatusCode::kOk);
  EXPECT_EQ(ReadCode(wrong), absl::StatusCode::kUnauthenticated);

  // Administration: admin only.
  v1::AddSiteRequest site;
  site.set_name("lab-b");
  site.set_dsn("host=/nonexistent dbname=roar");
  EXPECT_EQ(as_writer.AddSite(site).status().code(), absl::StatusCode::kPermissionDenied);
  EXPECT_EQ(none.ListTokens().status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(as_writer.ListTokens().status().code(), absl::StatusCode::kPermissionDenied);
  v1::CreateTokenRequest escalate;
  escalate.set_role(v1::TOKEN_ROLE_ADMIN);
  escalate.set_name("mine");
  EXPECT_EQ(as_writer.CreateToken(escalate).status().code(), absl::StatusCode::kPermissionDenied);
  v1::DefinePredicateRequest predicate;
  EXPECT_EQ(as_writer.DefinePredicate(predicate).status().code(),
            absl::StatusCode::kPermissionDenied);

  auto listed = as_admin.ListTokens();
  ASSERT_TRUE(listed.ok()) << listed.status();
  std::set<std::string> names;
  for (const auto& t : listed->tokens()) names.insert(t.name());
  EXPECT_EQ(names, (std::set<std::string>{"bootstrap-admin", "dashboard", "robot-1"}));

  // Only hashes are stored.
  auto stored = Psql(s.conninfo, "SELECT count(*) FROM roar.tokens WHERE hash = sha256('" +
                                     writer + "'::bytea)");
  EXPECT_EQ(stored.out, "1\n") << stored.err;
  auto plain = Psql(s.conninfo,
                    "SELECT count(*) FROM roar.tokens t WHERE position('" + writer +
                        "' IN t::text) > 0");
  EXPECT_EQ(plain.out, "0\n") << plain.err;
}

TEST(Tokens, RevokedTokensStopAndSqlMadeTokensWork) {
  AuthServer s(AuthMode::kWrites);
  ASSERT_NE(s.server, nullptr);
  std::string writer = s.Create(v1::TOKEN_ROLE_WRITER, "robot-1");
  Client as_writer = ClientWith(*s.server, writer);
  ASSERT_EQ(ObserveCode(as_writer), absl::StatusCode::kOk);

  // A second live token of the same name is refused.
  Client as_admin = ClientWith(*s.server, s.admin);
  v1::CreateTokenRequest again;
  again.set_role(v1::TOKEN_ROLE_READER);
  again.set_name("robot-1");
  EXPECT_EQ(as_admin.CreateToken(again).status().code(), absl::StatusCode::kAlreadyExists);
  v1::CreateTokenRequest bad_name;
  bad_name.set_role(v1::TOKEN_ROLE_READER);
  bad_name.set_name("has space");
  EXPECT_EQ(as_admin.CreateToken(bad_name).status().code(), absl::StatusCode::kInvalidArgument);
  v1::CreateTokenRequest bad_role;
  bad_role.set_role(static_cast<v1::TokenRole>(7));  // not a role of this protocol
  bad_role.set_name("robot-2");
  EXPECT_EQ(as_admin.CreateToken(bad_role).status().code(), absl::StatusCode::kInvalidArgument);

  v1::RevokeTokenRequest revoke;
  revoke.set_name("robot-1");
  ASSERT_TRUE(as_admin.RevokeToken(revoke).ok());
  EXPECT_TRUE(WaitFor([&] { return ObserveCode(as_writer) == absl::StatusCode::kUnauthenticated; }));
  EXPECT_EQ(as_admin.RevokeToken(revoke).status().code(), absl::StatusCode::kNotFound);

  // An administrator in psql: the server picks the token up by itself.
  auto made = Psql(s.conninfo, "SELECT roar.create_token('writer', 'sql-robot')");
  ASSERT_EQ(made.exit_code, 0) << made.err;
  std::string secret = made.out.substr(0, made.out.find('\n'));
  Client as_sql = ClientWith(*s.server, secret);
  EXPECT_TRUE(WaitFor([&] { return ObserveCode(as_sql) == absl::StatusCode::kOk; }));
  Psql(s.conninfo, "SELECT roar.revoke_token('sql-robot')");
  EXPECT_TRUE(WaitFor([&] { return ObserveCode(as_sql) == absl::StatusCode::kUnauthenticated; }));
}

// Token administration says what went wrong in the database by SQLSTATE: a
// refused value is the caller's to fix, a lost database is worth a retry.
TEST(Tokens, DatabaseErrorsAreMappedByWhatWentWrong) {
  AuthServer s(AuthMode::kWrites);
  ASSERT_NE(s.server, nullptr);
  std::string writer = s.Create(v1::TOKEN_ROLE_WRITER, "robot-1");
  Client as_writer = ClientWith(*s.server, writer);
  Client as_admin = ClientWith(*s.server, s.admin);
  auto create = [&](const std::string& name) {
    v1::CreateTokenRequest req;
    req.set_role(v1::TOKEN_ROLE_READER);
    req.set_name(name);
    return as_admin.CreateToken(req).status();
  };

  // The name is taken (the live-name unique index, 23505).
  absl::Status taken = create("robot-1");
  EXPECT_EQ(taken.code(), absl::StatusCode::kAlreadyExists) << taken;
  EXPECT_NE(taken.message().find("revoke it first or choose another name"), std::string::npos)
      << taken;

  // A site's own rule on names (a check constraint, 23514): the caller's to fix.
  auto policy = Psql(s.conninfo,
                     "ALTER TABLE roar.tokens ADD CONSTRAINT tokens_name_short "
                     "CHECK (length(name) <= 20)");
  ASSERT_EQ(policy.exit_code, 0) << policy.err;
  absl::Status refused = create("a-rather-long-robot-name");
  EXPECT_EQ(refused.code(), absl::StatusCode::kInvalidArgument) << refused;
  EXPECT_NE(refused.message().find("tokens_name_short"), std::string::npos) << refused;
  EXPECT_NE(refused.message().find("a-rather-long-robot-name"), std::string::npos) << refused;
  EXPECT_EQ(refused.message().find("DETAIL"), std::string::npos) << "no row dump: " << refused;

  // A name libpq would cut at its NUL byte is refused, not taken for "robot-1".
  v1::RevokeTokenRequest cut;
  cut.set_name(std::string("robot-1\0-other", 14));
  absl::Status nul = as_admin.RevokeToken(cut).status();
  EXPECT_EQ(nul.code(), absl::StatusCode::kInvalidArgument) << nul;
  EXPECT_EQ(ObserveCode(as_writer), absl::StatusCode::kOk) << "robot-1 was revoked";

  // The database refuses connections: worth a retry.
  auto name = Psql(s.conninfo, "SELECT current_database()");
  ASSERT_EQ(name.exit_code, 0) << name.err;
  const std::string database = name.out.substr(0, name.out.find('\n'));
  const std::string postgres = roar::testing::SharedCluster().pg().conninfo("postgres");
  ASSERT_EQ(Psql(postgres, "ALTER DATABASE " + database + " ALLOW_CONNECTIONS false").exit_code, 0);
  absl::Status down = create("robot-2");
  ASSERT_EQ(Psql(postgres, "ALTER DATABASE " + database + " ALLOW_CONNECTIONS true").exit_code, 0);
  EXPECT_EQ(down.code(), absl::StatusCode::kUnavailable) << down;
  EXPECT_NE(down.message().find("robot-2"), std::string::npos) << down;
  EXPECT_EQ(create("robot-2").code(), absl::StatusCode::kOk);
}

TEST(Tokens, AuthAllProtectsReadsButNotHealth) {
  AuthServer s(AuthMode::kAll);
  ASSERT_NE(s.server, nullptr);
  std::string reader = s.Create(v1::TOKEN_ROLE_READER, "dashboard");
  Client none = ClientWith(*s.server, "");
  Client as_reader = ClientWith(*s.server, reader);
  EXPECT_EQ(ReadCode(none), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(none.GetAffordances("knife").status().code(), absl::StatusCode::kUnauthenticated);
  EXPECT_EQ(ReadCode(as_reader), absl::StatusCode::kOk);
  auto health = none.Health();
  ASSERT_TRUE(health.ok()) << health.status();
  EXPECT_EQ(*health, ServingStatus::kServing);

  auto stream = none.Watch(v1::WatchAffordancesRequest{});
  v1::AffordanceChange change;
  EXPECT_FALSE(stream->Next(&change));
  EXPECT_EQ(stream->Finish().code(), absl::StatusCode::kUnauthenticated);
  auto allowed = as_reader.Watch(v1::WatchAffordancesRequest{});
  EXPECT_TRUE(allowed->Next(&change));  // the hello
  allowed->Cancel();
}

// The status of one call to server reflection without a token.
grpc::StatusCode ReflectionCode(const std::string& address) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  grpc::Slice empty("");  // an empty message (a ByteBuffer needs one slice)
  grpc::ByteBuffer request(&empty, 1), response;
  std::promise<grpc::Status> done;
  stub.UnaryCall(&context, "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", {},
                 &request, &response, [&](grpc::Status s) { done.set_value(std::move(s)); });
  return done.get_future().get().error_code();
}

// Reflection describes the whole API: under --auth all it is not offered
// (the .proto files describe the API), with --auth writes it is.
TEST(Tokens, ReflectionIsNotOfferedUnderAuthAll) {
  TempDir dir;
  {
    ServerProcess all({"--data-dir", (dir.path() / "all").string(), "--auth", "all",
                       "--admin-token-file", (dir.path() / "all.token").string()});
    ASSERT_GT(all.port(), 0);
    EXPECT_EQ(ReflectionCode(all.address()), grpc::StatusCode::UNIMPLEMENTED);
  }
  ServerProcess writes({"--data-dir", (dir.path() / "writes").string(), "--auth", "writes",
                        "--admin-token-file", (dir.path() / "writes.token").string()});
  ASSERT_GT(writes.port(), 0);
  EXPECT_NE(ReflectionCode(writes.address()), grpc::StatusCode::UNIMPLEMENTED);
}

TEST(Tokens, TheCliCreatesAndUsesTokens) {
  AuthServer s(AuthMode::kWrites);
  ASSERT_NE(s.server, nullptr);
  std::string admin_file = (s.dir.path() / "admin.token").string();
  auto created = RunCommand({CliBinary(), "--server", s.server->address(), "--token-file",
                             admin_file, "token", "create", "--role", "writer", "robot-7"});
  ASSERT_EQ(created.exit_code, 0) << created.err;
  EXPECT_TRUE(created.out.starts_with("roar_")) << created.out;
  std::string writer_file = (s.dir.path() / "robot-7.token").string();
  std::ofstream(writer_file) << created.out;

  auto refused = RunCommand({CliBinary(), "--server", s.server->address(), "observe", "cup",
                             "pour", "from", "1"});
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.err.find("needs a token with role writer"), std::string::npos) << refused.err;
  auto observed = RunCommand({CliBinary(), "--server", s.server->address(), "--token-file",
                              writer_file, "observe", "cup", "pour", "from", "1"});
  EXPECT_EQ(observed.exit_code, 0) << observed.err;

  auto listed = RunCommand({CliBinary(), "--server", s.server->address(), "--token-file",
                            admin_file, "token", "list", "--json"});
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  EXPECT_NE(listed.out.find("\"robot-7\""), std::string::npos) << listed.out;
  EXPECT_EQ(listed.out.find(created.out.substr(0, 20)), std::string::npos) << "no secrets listed";

  auto missing = RunCommand({CliBinary(), "--server", s.server->address(), "--token-file",
                             (s.dir.path() / "none").string(), "health"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("--token-file: cannot read"), std::string::npos) << missing.err;
}

// The server's connections run as the least-privileged role of their duty:
// taking a right from roar_writer stops Observe, and from roar_admin (not
// roar_writer) DefinePredicate.
TEST(LeastPrivilege, EachDutyRunsAsItsOwnRole) {
  std::string conninfo = FreshDatabase();
  auto started = Server::Start(ServerOptionsFor(conninfo));
  ROAR_ASSERT_OK(started);
  auto& server = *started;
  Client client(ClientOptions{.address = server->address(), .max_attempts = 1});
  ASSERT_EQ(ObserveCode(client, "knife"), absl::StatusCode::kOk);

  ASSERT_EQ(Psql(conninfo, "REVOKE INSERT ON roar.observations FROM roar_writer").exit_code, 0);
  auto refused = client.Observe(OneObservation("board"));
  EXPECT_EQ(refused.status().code(), absl::StatusCode::kPermissionDenied) << refused.status();
  ASSERT_EQ(Psql(conninfo, "GRANT INSERT ON roar.observations TO roar_writer").exit_code, 0);
  EXPECT_EQ(ObserveCode(client, "board"), absl::StatusCode::kOk);

  v1::DefinePredicateRequest define;
  define.mutable_predicate()->set_action("cut");
  define.mutable_predicate()->set_role("with");
  define.mutable_predicate()->set_name("cutWith");
  ROAR_ASSERT_OK(client.DefinePredicate(define));
  ASSERT_EQ(Psql(conninfo, "REVOKE UPDATE ON roar.predicates FROM roar_admin").exit_code, 0);
  define.mutable_predicate()->set_name("canCut");
  EXPECT_EQ(client.DefinePredicate(define).status().code(), absl::StatusCode::kPermissionDenied);
  ASSERT_EQ(Psql(conninfo, "GRANT UPDATE ON roar.predicates TO roar_admin").exit_code, 0);
  ROAR_ASSERT_OK(client.DefinePredicate(define));
}

// Certificates for the TLS tests, made with the openssl program.
struct Pki {
  TempDir dir;
  std::filesystem::path Path(const std::string& name) const { return dir.path() / name; }
  void Run(const std::vector<std::string>& argv) {
    auto r = RunCommand(argv);
    ASSERT_EQ(r.exit_code, 0) << argv[1] << ": " << r.err;
  }
  // A CA `name`.pem / `name`.key.
  void Ca(const std::string& name) {
    Run({"openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
         "-nodes", "-keyout", Path(name + ".key"), "-out", Path(name + ".pem"), "-days", "2",
         "-subj", "/CN=" + name});
  }
  // A certificate `name`.pem / `name`.key signed by `ca`, valid for 127.0.0.1.
  void Leaf(const std::string& name, const std::string& ca) {
    Run({"openssl", "req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
         "-keyout", Path(name + ".key"), "-out", Path(name + ".csr"), "-subj", "/CN=" + name});
    std::ofstream(Path(name + ".ext")) << "subjectAltName=DNS:localhost,IP:127.0.0.1\n";
    Run({"openssl", "x509", "-req", "-in", Path(name + ".csr"), "-CA", Path(ca + ".pem"),
         "-CAkey", Path(ca + ".key"), "-CAcreateserial", "-out", Path(name + ".pem"), "-days", "2",
         "-extfile", Path(name + ".ext")});
  }
  std::string Pem(const std::string& file) const { return ReadFile(Path(file)); }
};

std::unique_ptr<Server> TlsServer(const Pki& pki, bool mutual) {
  auto options = ServerOptionsFor(FreshDatabase());
  options.tls_cert = pki.Path("server.pem");
  options.tls_key = pki.Path("server.key");
  if (mutual) options.tls_client_ca = pki.Path("ca.pem");
  auto started = Server::Start(options);
  EXPECT_TRUE(started.ok()) << started.status();
  return started.ok() ? std::move(*started) : nullptr;
}

ClientOptions TlsClient(const Server& server, const std::string& ca_pem) {
  return ClientOptions{.address = server.address(),
                       .deadline = std::chrono::milliseconds(3000),
                       .max_attempts = 1,
                       .tls = true,
                       .tls_ca_pem = ca_pem};
}

TEST(Tls, ClientsThatTrustTheServersCaConnectOthersDoNot) {
  Pki pki;
  pki.Ca("ca");
  pki.Ca("other-ca");
  pki.Leaf("server", "ca");
  auto server = TlsServer(pki, false);
  ASSERT_NE(server, nullptr);

  Client trusted(TlsClient(*server, pki.Pem("ca.pem")));
  auto health = trusted.Health();
  ASSERT_TRUE(health.ok()) << health.status();
  EXPECT_EQ(*health, ServingStatus::kServing);
  EXPECT_EQ(trusted.Observe(OneObservation("knife")).status().code(), absl::StatusCode::kOk);
  EXPECT_EQ(ReadCode(trusted), absl::StatusCode::kOk);

  Client plaintext(ClientOptions{.address = server->address(),
                                 .deadline = std::chrono::milliseconds(3000),
                                 .max_attempts = 1});
  EXPECT_EQ(plaintext.Health().status().code(), absl::StatusCode::kUnavailable);
  Client untrusting(TlsClient(*server, pki.Pem("other-ca.pem")));
  EXPECT_EQ(untrusting.Health().status().code(), absl::StatusCode::kUnavailable);
}

TEST(Tls, MutualTlsNeedsAClientCertificateFromTheCa) {
  Pki pki;
  pki.Ca("ca");
  pki.Ca("other-ca");
  pki.Leaf("server", "ca");
  pki.Leaf("robot", "ca");
  pki.Leaf("stranger", "other-ca");
  auto server = TlsServer(pki, true);
  ASSERT_NE(server, nullptr);

  Client anonymous(TlsClient(*server, pki.Pem("ca.pem")));
  EXPECT_EQ(anonymous.Health().status().code(), absl::StatusCode::kUnavailable);
  auto stranger_options = TlsClient(*server, pki.Pem("ca.pem"));
  stranger_options.tls_cert_pem = pki.Pem("stranger.pem");
  stranger_options.tls_key_pem = pki.Pem("stranger.key");
  EXPECT_EQ(Client(stranger_options).Health().status().code(), absl::StatusCode::kUnavailable);
  auto robot_options = TlsClient(*server, pki.Pem("ca.pem"));
  robot_options.tls_cert_pem = pki.Pem("robot.pem");
  robot_options.tls_key_pem = pki.Pem("robot.key");
  Client robot(robot_options);
  EXPECT_EQ(ReadCode(robot), absl::StatusCode::kOk);

  // The CLI with the same files.
  auto cli = RunCommand({CliBinary(), "--server", server->address(), "--tls-ca",
                         pki.Path("ca.pem"), "--tls-cert", pki.Path("robot.pem"), "--tls-key",
                         pki.Path("robot.key"), "health"});
  EXPECT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_NE(cli.out.find("SERVING"), std::string::npos) << cli.out;
}

TEST(Tls, AKeyThatDoesNotMatchTheCertificateIsNamed) {
  Pki pki;
  pki.Ca("ca");
  pki.Leaf("server", "ca");
  pki.Leaf("other", "ca");
  auto options = ServerOptionsFor(FreshDatabase());
  options.tls_cert = pki.Path("server.pem");
  options.tls_key = pki.Path("other.key");
  auto started = Server::Start(options);
  ASSERT_FALSE(started.ok());
  EXPECT_EQ(started.status().code(), absl::StatusCode::kInvalidArgument) << started.status();
  EXPECT_NE(started.status().message().find("the TLS key does not match the certificate (" +
                                            pki.Path("other.key").string() + ", " +
                                            pki.Path("server.pem").string() + ")"),
            std::string::npos)
      << started.status();
  EXPECT_EQ(started.status().message().find("address in use"), std::string::npos);
  // --check-config says the same, without starting anything.
  auto checked = RunCommand({ServerBinary(), "--check-config", "--tls-cert", pki.Path("server.pem"),
                             "--tls-key", pki.Path("other.key")});
  EXPECT_EQ(checked.exit_code, 2);
  EXPECT_NE(checked.err.find("the TLS key does not match the certificate"), std::string::npos)
      << checked.err;

  // A PEM file that holds no key, and one that holds no certificate.
  options.tls_key = pki.Path("ca.pem");
  started = Server::Start(options);
  ASSERT_FALSE(started.ok());
  EXPECT_NE(started.status().message().find("--tls-key: '" + pki.Path("ca.pem").string() +
                                            "' holds no PEM private key"),
            std::string::npos)
      << started.status();
  options.tls_key = pki.Path("server.key");
  options.tls_cert = pki.Path("server.csr");
  started = Server::Start(options);
  ASSERT_FALSE(started.ok());
  EXPECT_NE(started.status().message().find("--tls-cert: '" + pki.Path("server.csr").string() +
                                            "' holds no PEM certificate"),
            std::string::npos)
      << started.status();

  // The pair that belongs together serves.
  options.tls_cert = pki.Path("server.pem");
  started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  EXPECT_TRUE(Client(TlsClient(**started, pki.Pem("ca.pem"))).Health().ok());
}

TEST(Tls, BadTlsSettingsAreNamed) {
  TempDir dir;
  std::ofstream(dir.path() / "not.pem") << "hello\n";
  auto half = RunCommand({ServerBinary(), "--check-config", "--tls-cert",
                          (dir.path() / "not.pem").string()});
  EXPECT_EQ(half.exit_code, 2);
  EXPECT_NE(half.err.find("--tls-cert and --tls-key go together"), std::string::npos) << half.err;

  auto options = ServerOptionsFor(FreshDatabase());
  options.tls_cert = dir.path() / "not.pem";
  options.tls_key = dir.path() / "missing.key";
  auto started = Server::Start(options);
  ASSERT_FALSE(started.ok());
  EXPECT_NE(started.status().message().find("missing.key"), std::string::npos)
      << started.status();
  options.tls_key = dir.path() / "not.pem";
  started = Server::Start(options);
  ASSERT_FALSE(started.ok());
  EXPECT_NE(started.status().message().find("is not a PEM file"), std::string::npos)
      << started.status();

  auto mode = RunCommand({ServerBinary(), "--check-config", "--auth", "some"});
  EXPECT_EQ(mode.exit_code, 2);
  EXPECT_NE(mode.err.find("--auth: expected off, writes or all"), std::string::npos) << mode.err;
}

}  // namespace
}  // namespace roar::server
