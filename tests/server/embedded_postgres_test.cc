// Tests of the embedded PostgreSQL cluster: start, stop, restart, users,
// directories and the errors a user meets.
#include "roar/server/embedded_postgres.h"

#include <pwd.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <pqxx/pqxx>

#include "roar_testing.h"

namespace roar::server {
namespace {
namespace fs = std::filesystem;
using roar::testing::TempDir;

EmbeddedPostgresOptions FastOptions(const fs::path& dir) {
  EmbeddedPostgresOptions o;
  o.data_dir = dir;
  o.durable = false;
  o.template_dir = roar::testing::ClusterTemplate();
  return o;
}

uid_t OwnerOf(pid_t pid) {
  struct stat st {};
  ::stat(("/proc/" + std::to_string(pid)).c_str(), &st);
  return st.st_uid;
}

uid_t ExpectedClusterUid() {
  if (::geteuid() != 0) return ::geteuid();
  return ::getpwnam("postgres")->pw_uid;
}

TEST(EmbeddedPostgres, StartsAcceptsConnectionsAndStops) {
  TempDir dir;
  auto pg = EmbeddedPostgres::Start(FastOptions(dir.path() / "data"));
  ROAR_ASSERT_OK(pg);
  EXPECT_TRUE((*pg)->running());
  pid_t pid = (*pg)->pid();
  EXPECT_EQ(OwnerOf(pid), ExpectedClusterUid()) << "postgres must run as the cluster user";
  {
    pqxx::connection c((*pg)->conninfo());
    pqxx::work w(c);
    EXPECT_EQ(w.exec1("SELECT current_database()")[0].as<std::string>(), "roar");
    // Unix socket only unless TCP is asked for.
    EXPECT_EQ(w.exec1("SHOW listen_addresses")[0].as<std::string>(), "");
    EXPECT_EQ(w.exec1("SHOW wal_level")[0].as<std::string>(), "logical");
  }
  EXPECT_LE((*pg)->socket_dir().size() + std::string("/.s.PGSQL.5432").size(), 107u);
  ROAR_EXPECT_OK((*pg)->Stop());
  EXPECT_FALSE((*pg)->running());
  EXPECT_NE(::kill(pid, 0), 0) << "the postmaster must be gone after Stop";
}

TEST(EmbeddedPostgres, RunsInitdbForANewDirectoryAndReusesAnExistingOne) {
  TempDir dir;
  EmbeddedPostgresOptions o;
  o.data_dir = dir.path() / "nested" / "data";  // parents are created too
  o.durable = false;
  {
    auto pg = EmbeddedPostgres::Start(o);
    ROAR_ASSERT_OK(pg);
    EXPECT_TRUE(fs::exists(o.data_dir / "PG_VERSION"));
    pqxx::connection c((*pg)->conninfo());
    pqxx::work w(c);
    w.exec("CREATE TABLE kept (v int); INSERT INTO kept VALUES (42)");
    w.commit();
  }
  auto again = EmbeddedPostgres::Start(o);
  ROAR_ASSERT_OK(again);
  pqxx::connection c((*again)->conninfo());
  pqxx::work w(c);
  EXPECT_EQ(w.exec1("SELECT v FROM kept")[0].as<int>(), 42);
}

TEST(EmbeddedPostgres, RestartsAfterStopAndAfterKillWithTheSameSocket) {
  TempDir dir;
  auto pg = EmbeddedPostgres::Start(FastOptions(dir.path() / "data"));
  ROAR_ASSERT_OK(pg);
  std::string info = (*pg)->conninfo();
  ROAR_ASSERT_OK((*pg)->Stop());
  ROAR_ASSERT_OK((*pg)->Restart());
  EXPECT_EQ((*pg)->conninfo(), info);
  { pqxx::connection c(info); }
  // SIGKILL leaves a stale postmaster.pid behind; the restart copes with it.
  (*pg)->Kill();
  EXPECT_FALSE((*pg)->running());
  EXPECT_TRUE(fs::exists((*pg)->data_dir() / "postmaster.pid"));
  ROAR_ASSERT_OK((*pg)->Restart());
  pqxx::connection c(info);
  pqxx::work w(c);
  EXPECT_EQ(w.exec1("SELECT 1")[0].as<int>(), 1);
}

TEST(EmbeddedPostgres, RefusesADataDirectoryAlreadyInUse) {
  TempDir dir;
  auto first = EmbeddedPostgres::Start(FastOptions(dir.path() / "data"));
  ROAR_ASSERT_OK(first);
  auto second = EmbeddedPostgres::Start(FastOptions(dir.path() / "data"));
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(second.status().message().find("already running"), std::string::npos)
      << second.status();
  EXPECT_NE(second.status().message().find(std::to_string((*first)->pid())), std::string::npos);
}

TEST(EmbeddedPostgres, RemovesAStaleLockFileNamingADeadProcess) {
  TempDir dir;
  fs::path data = dir.path() / "data";
  {
    auto pg = EmbeddedPostgres::Start(FastOptions(data));
    ROAR_ASSERT_OK(pg);
  }
  // A lock file left by a process that no longer exists.
  pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  ::waitpid(dead, nullptr, 0);
  {
    std::ofstream lock(data / "postmaster.pid");
    lock << dead << "\n" << data.string() << "\n";
  }
  auto pg = EmbeddedPostgres::Start(FastOptions(data));
  ROAR_ASSERT_OK(pg);
  EXPECT_TRUE((*pg)->running());
}

TEST(EmbeddedPostgres, NamesTheDirectoryTheClusterUserCannotEnterOrWrite) {
  // A 0700 directory owned by root is what `mktemp -d` gives; as root the
  // cluster runs as `postgres`, which cannot enter it. As an ordinary user the
  // same happens with a directory the user may not write.
  std::string tmpl = "/tmp/roar-closed-XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  ASSERT_NE(::mkdtemp(buf.data()), nullptr);
  fs::path closed = buf.data();
  if (::geteuid() != 0) ::chmod(closed.c_str(), 0500);
  EmbeddedPostgresOptions o;
  o.data_dir = closed / "data";
  auto pg = EmbeddedPostgres::Start(o);
  ::chmod(closed.c_str(), 0700);
  fs::remove_all(closed);
  ASSERT_FALSE(pg.ok());
  EXPECT_EQ(pg.status().code(), absl::StatusCode::kPermissionDenied) << pg.status();
  EXPECT_NE(pg.status().message().find(closed.string()), std::string::npos) << pg.status();
}

TEST(EmbeddedPostgres, ReportsMissingBinaries) {
  TempDir dir;
  EmbeddedPostgresOptions o = FastOptions(dir.path() / "data");
  o.bin_dir = "/nonexistent/postgresql/bin";
  auto pg = EmbeddedPostgres::Start(o);
  ASSERT_FALSE(pg.ok());
  EXPECT_EQ(pg.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(pg.status().message().find("/nonexistent/postgresql/bin"), std::string::npos);
}

TEST(EmbeddedPostgres, RejectsANonEmptyDirectoryThatHoldsNoCluster) {
  TempDir dir;
  fs::create_directories(dir.path() / "data");
  std::ofstream(dir.path() / "data" / "notes.txt") << "mine";
  auto pg = EmbeddedPostgres::Start(FastOptions(dir.path() / "data"));
  ASSERT_FALSE(pg.ok());
  EXPECT_EQ(pg.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(pg.status().message().find("not empty"), std::string::npos) << pg.status();
}

TEST(EmbeddedPostgres, AFailedStartReportsTheTailOfTheServerLog) {
  TempDir dir;
  EmbeddedPostgresOptions o = FastOptions(dir.path() / "data");
  o.settings.emplace_back("shared_buffers", "not-a-size");
  auto pg = EmbeddedPostgres::Start(o);
  ASSERT_FALSE(pg.ok());
  EXPECT_EQ(pg.status().code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(pg.status().message().find("exited during start-up"), std::string::npos);
  EXPECT_NE(pg.status().message().find("shared_buffers"), std::string::npos) << pg.status();
}

TEST(EmbeddedPostgres, RunsAsAnOrdinaryUser) {
  // As root: a child process becomes `nobody` and runs a cluster of its own,
  // which then runs as nobody (no user switch). As an ordinary user already,
  // the same happens in-process.
  TempDir dir;
  fs::path data = dir.path() / "data";
  passwd* nobody = ::getpwnam("nobody");
  ASSERT_NE(nobody, nullptr);
  auto run = [&]() -> int {
    EmbeddedPostgresOptions o;
    o.data_dir = data;
    o.durable = false;
    auto pg = EmbeddedPostgres::Start(o);
    if (!pg.ok()) {
      std::fprintf(stderr, "%s\n", pg.status().ToString().c_str());
      return 10;
    }
    if (OwnerOf((*pg)->pid()) != ::geteuid()) return 11;
    try {
      pqxx::connection c((*pg)->conninfo());
      pqxx::work w(c);
      if (w.exec1("SELECT 7")[0].as<int>() != 7) return 12;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s\n", e.what());
      return 13;
    }
    return (*pg)->Stop().ok() ? 0 : 14;
  };
  if (::geteuid() != 0) {
    EXPECT_EQ(run(), 0);
    return;
  }
  ::chown(dir.path().c_str(), nobody->pw_uid, nobody->pw_gid);
  pid_t child = ::fork();
  if (child == 0) {
    if (::setgid(nobody->pw_gid) != 0 || ::setuid(nobody->pw_uid) != 0) ::_exit(20);
    ::setenv("HOME", "/tmp", 1);
    ::_exit(run());
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the cluster must run as nobody";
}

TEST(EmbeddedPostgres, DefaultDataDirectoryFitsTheUser) {
  fs::path d = DefaultDataDir();
  if (::geteuid() == 0) {
    EXPECT_EQ(d, fs::path("/var/lib/roar/data"));
  } else {
    EXPECT_NE(d.string().find("roar"), std::string::npos);
  }
}

}  // namespace
}  // namespace roar::server
