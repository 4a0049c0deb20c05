// Per-duty logins: the read model, the write pool and administration connect
// as roar_reader, roar_writer and roar_admin, and none can become a stronger
// role. Real server, real embedded PostgreSQL.
#include <pqxx/pqxx>
#include <set>
#include <string>

#include "roar/client/client.h"
#include "roar/server/embedded_postgres.h"
#include "roar/server/server.h"
#include "roar_testing.h"

namespace roar::server {
namespace {
using roar::testing::SqlStateOf;
using roar::testing::TempDir;
using roar::testing::WaitFor;

// The login users of the server's own connections to its database.
std::set<std::string> LoginsOf(const std::string& owner_conninfo) {
  pqxx::connection c(owner_conninfo);
  pqxx::nontransaction tx(c);
  std::set<std::string> users;
  for (const auto& r : tx.exec("SELECT usename FROM pg_stat_activity WHERE datname = "
                               "current_database() AND pid <> pg_backend_pid() AND "
                               "backend_type = 'client backend'")) {
    users.insert(r[0].as<std::string>());
  }
  return users;
}

std::string As(const EmbeddedPostgres& pg, const std::string& user) {
  return pg.conninfo() + " user=" + user;
}

TEST(DutyLogins, TheEmbeddedClusterIsReachedAsOneRolePerDuty) {
  TempDir dir;
  ServerOptions options = roar::testing::ServerOptionsFor("");
  options.data_dir = dir.path() / "data";
  options.pg_template_dir = roar::testing::ClusterTemplate();
  options.durable = false;
  auto started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  auto& server = *started;
  Client client(ClientOptions{.address = server->address()});
  ROAR_ASSERT_OK(client.Observe(roar::testing::OneObservation("knife")));
  v1::DefinePredicateRequest define;
  define.mutable_predicate()->set_name("cutWith");
  define.mutable_predicate()->set_action("cut");
  define.mutable_predicate()->set_role("with");
  ROAR_ASSERT_OK(client.DefinePredicate(define));
  ASSERT_TRUE(WaitFor([&] { return client.GetAffordances("knife").ok(); }));

  const EmbeddedPostgres& pg = *server->embedded_postgres();
  const auto logins = LoginsOf(pg.conninfo());
  EXPECT_TRUE(logins.count("roar_reader")) << "the read model";
  EXPECT_TRUE(logins.count("roar_writer")) << "the write pool";
  EXPECT_TRUE(logins.count("roar_admin")) << "administration";

  // A login cannot take on a role it is not a member of.
  for (const char* stronger : {"roar_writer", "roar_admin", "postgres"}) {
    EXPECT_EQ(SqlStateOf([&] {
                pqxx::connection c(As(pg, "roar_reader"));
                pqxx::nontransaction tx(c);
                tx.exec(std::string("SET ROLE ") + stronger);
              }),
              "42501")
        << "roar_reader became " << stronger;
  }
  for (const char* stronger : {"roar_admin", "postgres"}) {
    EXPECT_EQ(SqlStateOf([&] {
                pqxx::connection c(As(pg, "roar_writer"));
                pqxx::nontransaction tx(c);
                tx.exec(std::string("SET ROLE ") + stronger);
              }),
              "42501")
        << "roar_writer became " << stronger;
  }
  // And the reader reads but cannot write, nor read the tokens.
  EXPECT_EQ(SqlStateOf([&] {
              pqxx::connection c(As(pg, "roar_reader"));
              pqxx::nontransaction tx(c);
              tx.exec("SELECT count(*) FROM roar.observations");
            }),
            "");
  EXPECT_EQ(SqlStateOf([&] {
              pqxx::connection c(As(pg, "roar_reader"));
              pqxx::nontransaction tx(c);
              tx.exec("INSERT INTO roar.objects(name) VALUES ('spoon')");
            }),
            "42501");
  EXPECT_EQ(SqlStateOf([&] {
              pqxx::connection c(As(pg, "roar_reader"));
              pqxx::nontransaction tx(c);
              tx.exec("SELECT count(*) FROM roar.tokens");
            }),
            "42501");
}

TEST(DutyLogins, WithAnExternalDatabaseTheyAreAskedFor) {
  const std::string db = roar::testing::FreshDatabase();
  ServerOptions options = roar::testing::ServerOptionsFor(db);
  options.db_duty_logins = true;
  auto started = Server::Start(options);
  ROAR_ASSERT_OK(started);
  Client client(ClientOptions{.address = (*started)->address()});
  ROAR_ASSERT_OK(client.Observe(roar::testing::OneObservation("bowl", "pour", "into")));
  ASSERT_TRUE(WaitFor([&] { return client.GetAffordances("bowl").ok(); }));
  const auto logins = LoginsOf(db);
  EXPECT_TRUE(logins.count("roar_reader"));
  EXPECT_TRUE(logins.count("roar_writer"));
}

}  // namespace
}  // namespace roar::server
