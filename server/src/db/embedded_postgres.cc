// Embedded PostgreSQL cluster management (initdb, start, readiness, stop).
#include "roar/server/embedded_postgres.h"

#include <fcntl.h>
#include <grp.h>
#include <libpq-fe.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/shm.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "db/pg_status.h"
#include "roar/common/log.h"
#include "roar/common/status.h"

namespace roar::server {
namespace fs = std::filesystem;
namespace {

// The identity the cluster's processes run as.
struct RunAs {
  bool switch_user = false;  // true when we are root and run as `postgres`
  uid_t uid = 0;
  gid_t gid = 0;
  std::vector<gid_t> groups;
  std::string name;
};

absl::StatusOr<RunAs> ClusterUser() {
  RunAs who;
  if (::geteuid() != 0) {
    who.uid = ::geteuid();
    who.gid = ::getegid();
    if (passwd* pw = ::getpwuid(who.uid); pw != nullptr) who.name = pw->pw_name;
    if (who.name.empty()) who.name = std::to_string(who.uid);
    return who;
  }
  passwd* pw = ::getpwnam("postgres");
  if (pw == nullptr) {
    return absl::FailedPreconditionError(
        "running as root, but there is no 'postgres' system user to run PostgreSQL as "
        "(PostgreSQL refuses to run as root; install postgresql-15, which creates it)");
  }
  who.switch_user = true;
  who.uid = pw->pw_uid;
  who.gid = pw->pw_gid;
  who.name = pw->pw_name;
  int n = 64;
  who.groups.resize(n);
  if (::getgrouplist(pw->pw_name, pw->pw_gid, who.groups.data(), &n) < 0) {
    who.groups.resize(n);
    ::getgrouplist(pw->pw_name, pw->pw_gid, who.groups.data(), &n);
  }
  who.groups.resize(n);
  return who;
}

bool IsExecutable(const fs::path& p) {
  return ::access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p);
}

absl::StatusOr<std::string> FindBinDir(const std::string& requested) {
  std::vector<std::string> tried;
  auto has_both = [&](const fs::path& dir) {
    tried.push_back(dir.string());
    return IsExecutable(dir / "initdb") && IsExecutable(dir / "postgres");
  };
  if (!requested.empty()) {
    if (has_both(requested)) return requested;
    return absl::NotFoundError(
        absl::StrCat("PostgreSQL binaries initdb and postgres not found in '", requested, "'"));
  }
  if (const char* env = std::getenv("ROAR_PG_BINDIR"); env != nullptr && *env != '\0') {
    if (has_both(env)) return std::string(env);
    return absl::NotFoundError(absl::StrCat(
        "PostgreSQL binaries initdb and postgres not found in ROAR_PG_BINDIR='", env, "'"));
  }
  std::error_code ec;
  std::vector<std::pair<int, fs::path>> versions;
  for (const auto& entry : fs::directory_iterator("/usr/lib/postgresql", ec)) {
    int v = std::atoi(entry.path().filename().c_str());
    if (v > 0) versions.emplace_back(v, entry.path() / "bin");
  }
  std::sort(versions.rbegin(), versions.rend());
  for (const auto& [v, dir] : versions) {
    if (has_both(dir)) return dir.string();
  }
  if (const char* path = std::getenv("PATH"); path != nullptr) {
    std::string_view rest(path);
    while (!rest.empty()) {
      auto colon = rest.find(':');
      std::string dir(rest.substr(0, colon));
      if (!dir.empty() && has_both(dir)) return dir;
      if (colon == std::string_view::npos) break;
      rest.remove_prefix(colon + 1);
    }
  }
  return absl::NotFoundError(absl::StrCat(
      "PostgreSQL server binaries (initdb, postgres) not found; looked in "
      "/usr/lib/postgresql/*/bin "
      "and $PATH. Install postgresql-15 (scripts/install-deps) or set ROAR_PG_BINDIR"));
}

// In a forked child: become `who`. Only async-signal-safe calls.
void BecomeUser(const RunAs& who) {
  if (!who.switch_user) return;
  if (::setgroups(who.groups.size(), who.groups.data()) != 0 || ::setgid(who.gid) != 0 ||
      ::setuid(who.uid) != 0) {
    ::_exit(126);
  }
}

// Argument vector kept alive for execv.
struct Argv {
  std::vector<std::string> args;
  std::vector<char*> ptrs;
  explicit Argv(std::vector<std::string> a) : args(std::move(a)) {
    for (auto& s : args) ptrs.push_back(s.data());
    ptrs.push_back(nullptr);
  }
};

// Runs a program to completion as `who`, capturing its output.
absl::StatusOr<int> RunAndCapture(const RunAs& who, std::vector<std::string> args,
                                  std::string* output) {
  Argv argv(std::move(args));
  int pipefd[2];
  if (::pipe2(pipefd, O_CLOEXEC) != 0) return absl::InternalError("pipe failed");
  pid_t pid = ::fork();
  if (pid < 0) return absl::InternalError(absl::StrCat("fork failed: ", std::strerror(errno)));
  if (pid == 0) {
    ::dup2(pipefd[1], STDOUT_FILENO);
    ::dup2(pipefd[1], STDERR_FILENO);
    BecomeUser(who);
    ::chdir("/");
    ::execv(argv.ptrs[0], argv.ptrs.data());
    ::_exit(127);
  }
  ::close(pipefd[1]);
  char buf[4096];
  ssize_t n;
  while ((n = ::read(pipefd[0], buf, sizeof buf)) > 0 || (n < 0 && errno == EINTR)) {
    if (n > 0) output->append(buf, n);
  }
  ::close(pipefd[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::string Tail(const std::string& text, int lines) {
  std::deque<std::string> keep;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    keep.emplace_back(text.substr(start, end - start));
    if (static_cast<int>(keep.size()) > lines) keep.pop_front();
    start = end + 1;
  }
  return absl::StrJoin(keep, "\n");
}

// Checks that `who` can search (enter) every directory from / down to `dir`;
// names the first one it cannot.
absl::Status CheckSearchable(const RunAs& who, const fs::path& dir) {
  std::vector<fs::path> chain;
  for (fs::path p = dir;; p = p.parent_path()) {
    chain.push_back(p);
    if (p == p.root_path() || p.empty()) break;
  }
  std::reverse(chain.begin(), chain.end());
  if (!who.switch_user) return absl::OkStatus();  // the caller itself reached it
  std::vector<std::string> names;
  for (const auto& p : chain) names.push_back(p.string());
  int pipefd[2];
  if (::pipe2(pipefd, O_CLOEXEC) != 0) return absl::InternalError("pipe failed");
  pid_t pid = ::fork();
  if (pid < 0) return absl::InternalError("fork failed");
  if (pid == 0) {
    BecomeUser(who);
    int bad = -1;
    for (size_t i = 0; i < names.size(); ++i) {
      if (::access(names[i].c_str(), X_OK) != 0) {
        bad = static_cast<int>(i);
        break;
      }
    }
    ssize_t w = ::write(pipefd[1], &bad, sizeof bad);
    ::_exit(w == sizeof bad ? 0 : 1);
  }
  ::close(pipefd[1]);
  int bad = -2;
  ssize_t r = ::read(pipefd[0], &bad, sizeof bad);
  ::close(pipefd[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (r != sizeof bad || bad == -2) {
    return absl::InternalError(
        absl::StrCat("could not check directory access as user '", who.name, "'"));
  }
  if (bad >= 0) {
    struct stat st {};
    ::stat(names[bad].c_str(), &st);
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", st.st_mode & 07777);
    return absl::PermissionDeniedError(absl::StrCat(
        "PostgreSQL runs as system user '", who.name, "', which cannot enter directory '",
        names[bad], "' (mode ", mode, ", owner uid ", st.st_uid,
        "); choose a data directory it can reach (e.g. under /var/lib or /tmp) or make '",
        names[bad], "' searchable (chmod o+x)"));
  }
  return absl::OkStatus();
}

// Creates `dir` and missing parents; new parents get mode 0755 so that the
// cluster user can pass through them.
absl::Status CreateDirs(const fs::path& dir) {
  std::vector<fs::path> missing;
  for (fs::path p = dir; !p.empty() && !fs::exists(p); p = p.parent_path()) {
    missing.push_back(p);
    if (p == p.root_path()) break;
  }
  std::reverse(missing.begin(), missing.end());
  for (const auto& p : missing) {
    if (::mkdir(p.c_str(), 0755) != 0 && errno != EEXIST) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot create directory '", p.string(), "': ", std::strerror(errno)));
    }
    ::chmod(p.c_str(), 0755);
  }
  return absl::OkStatus();
}

// Prepares the data directory: exists, owned by the cluster user, mode 0700.
// Returns true if it already holds a cluster.
absl::StatusOr<bool> PrepareDataDir(const RunAs& who, const fs::path& data_dir) {
  std::error_code ec;
  if (fs::exists(data_dir / "PG_VERSION", ec)) {
    struct stat st {};
    if (::stat(data_dir.c_str(), &st) != 0) {
      return absl::PermissionDeniedError(absl::StrCat(
          "cannot read data directory '", data_dir.string(), "': ", std::strerror(errno)));
    }
    if (st.st_uid != who.uid) {
      return absl::FailedPreconditionError(
          absl::StrCat("data directory '", data_dir.string(), "' is owned by uid ", st.st_uid,
                       ", but the cluster runs as '", who.name, "' (uid ", who.uid, ")"));
    }
    return true;
  }
  ROAR_RETURN_IF_ERROR(CreateDirs(data_dir.parent_path()));
  if (fs::exists(data_dir, ec)) {
    if (!fs::is_directory(data_dir, ec)) {
      return absl::FailedPreconditionError(
          absl::StrCat("data directory '", data_dir.string(), "' exists and is not a directory"));
    }
    if (!fs::is_empty(data_dir, ec)) {
      return absl::FailedPreconditionError(
          absl::StrCat("data directory '", data_dir.string(),
                       "' is not empty and holds no PostgreSQL cluster (no PG_VERSION); choose an "
                       "empty or new directory"));
    }
  } else if (::mkdir(data_dir.c_str(), 0700) != 0) {
    return absl::PermissionDeniedError(absl::StrCat(
        "cannot create data directory '", data_dir.string(), "': ", std::strerror(errno)));
  }
  if (::access(data_dir.c_str(), W_OK) != 0) {
    return absl::PermissionDeniedError(
        absl::StrCat("data directory '", data_dir.string(), "' is not writable"));
  }
  if (who.switch_user && ::chown(data_dir.c_str(), who.uid, who.gid) != 0) {
    return absl::PermissionDeniedError(absl::StrCat("cannot give data directory '",
                                                    data_dir.string(), "' to user '", who.name,
                                                    "': ", std::strerror(errno)));
  }
  ::chmod(data_dir.c_str(), 0700);
  return false;
}

absl::Status InitCluster(const RunAs& who, const std::string& bin_dir,
                         const EmbeddedPostgresOptions& options) {
  ROAR_RETURN_IF_ERROR(CheckSearchable(who, options.data_dir.parent_path()));
  std::string output;
  if (!options.template_dir.empty() && fs::exists(options.template_dir / "PG_VERSION")) {
    ROAR_ASSIGN_OR_RETURN(int rc,
                          RunAndCapture(who,
                                        {"/bin/cp", "-a", (options.template_dir / ".").string(),
                                         options.data_dir.string()},
                                        &output));
    if (rc != 0) {
      return absl::InternalError(absl::StrCat("copying cluster template '",
                                              options.template_dir.string(),
                                              "' failed: ", Tail(output, 10)));
    }
    return absl::OkStatus();
  }
  std::vector<std::string> args = {bin_dir + "/initdb",
                                   "-D",
                                   options.data_dir.string(),
                                   "-U",
                                   "postgres",
                                   "-E",
                                   "UTF8",
                                   "--no-locale",
                                   "--auth-local=trust",
                                   "--auth-host=scram-sha-256",
                                   "--no-instructions"};
  if (!options.durable) args.push_back("--no-sync");
  log::Info("initdb").Kv("data_dir", options.data_dir.string()).Kv("user", who.name);
  ROAR_ASSIGN_OR_RETURN(int rc, RunAndCapture(who, args, &output));
  if (rc != 0) {
    return absl::InternalError(absl::StrCat("initdb failed for '", options.data_dir.string(),
                                            "' (exit ", rc, "):\n", Tail(output, 15)));
  }
  return absl::OkStatus();
}

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A postmaster.pid naming a live postgres means the cluster is in use; one
// naming a dead process is stale and removed.
absl::Status CheckLockFile(const fs::path& data_dir) {
  fs::path lock = data_dir / "postmaster.pid";
  std::error_code ec;
  if (!fs::exists(lock, ec)) return absl::OkStatus();
  std::string text = ReadFile(lock);
  pid_t other = static_cast<pid_t>(std::atol(text.c_str()));
  auto alive = [other] { return ::kill(other, 0) == 0 || errno == EPERM; };
  if (other > 0 && alive()) {
    fs::path proc = fs::path("/proc") / std::to_string(other);
    std::string comm = ReadFile(proc / "comm");
    // A postmaster whose server died (kill -9) was re-parented to init and
    // told to stop by its parent-death signal: wait for it to finish.
    std::string status = ReadFile(proc / "status");
    bool orphan = status.find("\nPPid:\t1\n") != std::string::npos;
    if ((comm.starts_with("postgres") || comm.starts_with("postmaster")) && orphan) {
      log::Warning("waiting_for_previous_postgres").Kv("pid", other).Kv("file", lock.string());
      auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
      while (alive() && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    if (!alive()) {
      if (!fs::exists(lock, ec)) return absl::OkStatus();
    } else if (comm.starts_with("postgres") || comm.starts_with("postmaster")) {
      return absl::FailedPreconditionError(absl::StrCat(
          "a PostgreSQL server (pid ", other, ") is already running on data directory '",
          data_dir.string(), "' (lock file ", lock.string(), "); stop it first"));
    }
  }
  log::Warning("stale_lock_file_removed").Kv("file", lock.string()).Kv("pid", other);
  fs::remove(lock, ec);
  if (ec) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot remove stale lock file '", lock.string(), "': ", ec.message()));
  }
  return absl::OkStatus();
}

}  // namespace

fs::path DefaultDataDir() {
  if (::geteuid() == 0) return "/var/lib/roar/data";
  if (const char* xdg = std::getenv("XDG_DATA_HOME"); xdg != nullptr && *xdg != '\0') {
    return fs::path(xdg) / "roar" / "data";
  }
  if (const char* home = std::getenv("HOME"); home != nullptr && *home != '\0') {
    return fs::path(home) / ".local" / "share" / "roar" / "data";
  }
  return fs::temp_directory_path() / ("roar-" + std::to_string(::geteuid())) / "data";
}

EmbeddedPostgres::EmbeddedPostgres(EmbeddedPostgresOptions options)
    : options_(std::move(options)) {}

EmbeddedPostgres::~EmbeddedPostgres() {
  if (pid_ > 0) {
    if (absl::Status s = Stop(); !s.ok())
      log::Warning("postgres_stop_failed").Kv("error", s.message());
  }
  if (!socket_dir_.empty()) {
    std::error_code ec;
    fs::remove_all(socket_dir_, ec);
  }
}

absl::Status EmbeddedPostgres::InitDataDir(const EmbeddedPostgresOptions& options) {
  if (options.data_dir.empty()) return absl::InvalidArgumentError("data directory not set");
  ROAR_ASSIGN_OR_RETURN(RunAs who, ClusterUser());
  ROAR_ASSIGN_OR_RETURN(std::string bin_dir, FindBinDir(options.bin_dir));
  EmbeddedPostgresOptions opts = options;
  opts.data_dir = fs::absolute(options.data_dir).lexically_normal();
  ROAR_ASSIGN_OR_RETURN(bool exists, PrepareDataDir(who, opts.data_dir));
  if (exists) {
    return absl::AlreadyExistsError(
        absl::StrCat("'", opts.data_dir.string(), "' already holds a PostgreSQL cluster"));
  }
  return InitCluster(who, bin_dir, opts);
}

absl::StatusOr<std::unique_ptr<EmbeddedPostgres>> EmbeddedPostgres::Start(
    EmbeddedPostgresOptions options) {
  if (options.data_dir.empty()) return absl::InvalidArgumentError("data directory not set");
  options.data_dir = fs::absolute(options.data_dir).lexically_normal();
  if (!options.data_dir.has_filename()) options.data_dir = options.data_dir.parent_path();
  std::unique_ptr<EmbeddedPostgres> pg(new EmbeddedPostgres(std::move(options)));
  ROAR_ASSIGN_OR_RETURN(pg->bin_dir_, FindBinDir(pg->options_.bin_dir));
  ROAR_ASSIGN_OR_RETURN(RunAs who, ClusterUser());
  ROAR_ASSIGN_OR_RETURN(bool exists, PrepareDataDir(who, pg->options_.data_dir));
  ROAR_RETURN_IF_ERROR(CheckSearchable(who, pg->options_.data_dir));
  if (!exists) ROAR_RETURN_IF_ERROR(InitCluster(who, pg->bin_dir_, pg->options_));

  // A short private socket directory (unix socket paths are limited to 107
  // bytes), so that parallel clusters never collide.
  char tmpl[] = "/tmp/roarpg-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot create a socket directory under /tmp: ", std::strerror(errno)));
  }
  pg->socket_dir_ = tmpl;
  if (who.switch_user && ::chown(tmpl, who.uid, who.gid) != 0) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot give socket directory '", tmpl, "' to user '", who.name, "'"));
  }
  if (pg->options_.tcp_port > 0) pg->port_ = pg->options_.tcp_port;
  ROAR_RETURN_IF_ERROR(pg->Launch());
  ROAR_RETURN_IF_ERROR(pg->EnsureDatabase());
  return pg;
}

absl::Status EmbeddedPostgres::Restart() {
  if (running()) return absl::OkStatus();
  pid_ = 0;
  ROAR_RETURN_IF_ERROR(Launch());
  return EnsureDatabase();
}

std::vector<std::string> ReplicationRoleHbaLines(const std::string& database,
                                                 const std::vector<std::string>& allow) {
  const std::string db = database.empty() ? "roar" : database;
  std::vector<std::string> lines = {
      // No physical replication (pg_basebackup) for the peers' role.
      "host    replication  roar_replication  all           reject",
      "local   replication  roar_replication                reject",
      // Logical replication connections match by database: only ROAR's.
      "host    " + db + "  roar_replication  127.0.0.1/32  scram-sha-256",
      "host    " + db + "  roar_replication  ::1/128       scram-sha-256",
  };
  lines.insert(lines.end(), allow.begin(), allow.end());
  // Every other database, and the unix socket, refuse it.
  lines.push_back("host    all          roar_replication  all           reject");
  lines.push_back("local   all          roar_replication                reject");
  return lines;
}

fs::path EmbeddedPostgres::log_file() const { return options_.data_dir / "postgres.log"; }

std::string EmbeddedPostgres::LogTail(int lines) const { return Tail(ReadFile(log_file()), lines); }

namespace {

// Rewrites the block of pg_hba.conf that roar manages (between markers), at
// the top of the file: PostgreSQL takes the first line that matches, so the
// replication role's restrictions come before initdb's `host replication all`
// and `host all all` lines.
absl::Status WriteHbaLines(const fs::path& data_dir, const std::vector<std::string>& lines) {
  static const std::string kBegin = "# --- roar: managed by roar-server, rewritten at start ---";
  static const std::string kEnd = "# --- roar: end ---";
  fs::path hba = data_dir / "pg_hba.conf";
  std::string text = ReadFile(hba);
  if (auto b = text.find(kBegin); b != std::string::npos) {
    auto e = text.find(kEnd, b);
    text.erase(b, e == std::string::npos ? std::string::npos : e + kEnd.size() + 1 - b);
  }
  std::string block;
  if (!lines.empty()) {
    block += kBegin + "\n";
    for (const auto& l : lines) block += l + "\n";
    block += kEnd + "\n";
  }
  text = block + text;
  // Rewriting in place keeps the file's owner (the cluster user).
  std::ofstream out(hba, std::ios::trunc);
  out << text;
  if (!out) return absl::PermissionDeniedError(absl::StrCat("cannot write ", hba.string()));
  return absl::OkStatus();
}

}  // namespace

absl::Status EmbeddedPostgres::Launch() {
  ROAR_ASSIGN_OR_RETURN(RunAs who, ClusterUser());
  ROAR_RETURN_IF_ERROR(CheckLockFile(options_.data_dir));
  std::vector<std::string> hba = ReplicationRoleHbaLines(options_.database, options_.hba_lines);
  ROAR_RETURN_IF_ERROR(WriteHbaLines(options_.data_dir, hba));
  std::vector<std::string> args = {
      bin_dir_ + "/postgres", "-D", options_.data_dir.string(), "-k", socket_dir_, "-p",
      std::to_string(port_)};
  auto set = [&](const std::string& name, const std::string& value) {
    args.push_back("-c");
    args.push_back(name + "=" + value);
  };
  set("listen_addresses", options_.tcp_port > 0 ? options_.listen_addresses : "");
  set("unix_socket_permissions", "0700");
  set("logging_collector", "off");
  // The SQLSTATE (%e) lets roar-server tell a peer's row that cannot be
  // applied from a dropped connection (sites.h).
  set("log_line_prefix", "%m [%p] %e ");
  set("max_connections", "200");
  set("wal_level", "logical");
  set("max_wal_senders", "16");
  set("max_replication_slots", "16");
  // Restart a subscription's stopped worker after 1 s, not PostgreSQL's 5 s.
  set("wal_retrieve_retry_interval", "1s");
  // The server restarts a crashed cluster by itself, and writes wait for the
  // crash recovery: checkpoints at least every 30 s (PostgreSQL's least;
  // default 5 min, or 1 GB of WAL), so that it replays at most about 30 s of
  // writes, and one syncfs() of the file system instead of an fsync of every
  // file of the data directory before the replay (seconds on a busy disk).
  set("checkpoint_timeout", "30s");
  set("max_wal_size", "256MB");
  set("recovery_init_sync_method", "syncfs");
  if (!options_.durable) {
    set("fsync", "off");
    set("synchronous_commit", "off");
    set("full_page_writes", "off");
  }
  for (const auto& [k, v] : options_.settings) set(k, v);
  Argv argv(std::move(args));
  std::string log_path = log_file().string();
  pid_t parent = ::getpid();

  pid_t pid = ::fork();
  if (pid < 0) return absl::InternalError(absl::StrCat("fork failed: ", std::strerror(errno)));
  if (pid == 0) {
    // Own session: a Ctrl-C at the terminal reaches roar-server, which stops
    // the cluster in order, not postgres directly.
    ::setsid();
    BecomeUser(who);
    // If our parent dies without stopping the cluster, shut it down fast.
    ::prctl(PR_SET_PDEATHSIG, SIGINT);
    if (::getppid() != parent) ::_exit(1);
    int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0600);
    if (fd >= 0) {
      ::dup2(fd, STDOUT_FILENO);
      ::dup2(fd, STDERR_FILENO);
    }
    int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    ::chdir("/");
    ::execv(argv.ptrs[0], argv.ptrs.data());
    ::_exit(127);
  }
  pid_ = pid;
  return WaitReady();
}

absl::Status EmbeddedPostgres::WaitReady() {
  auto deadline = std::chrono::steady_clock::now() + options_.start_timeout;
  std::string info = conninfo("postgres");
  while (true) {
    int status = 0;
    pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      pid_ = 0;
      return absl::UnavailableError(absl::StrCat(
          "PostgreSQL exited during start-up (", WIFEXITED(status) ? "exit " : "signal ",
          WIFEXITED(status) ? WEXITSTATUS(status) : WTERMSIG(status), "), data directory '",
          options_.data_dir.string(), "'; last lines of ", log_file().string(), ":\n",
          LogTail(20)));
    }
    if (PQping(info.c_str()) == PQPING_OK) return absl::OkStatus();
    if (std::chrono::steady_clock::now() > deadline) {
      Kill();
      return absl::DeadlineExceededError(absl::StrCat(
          "PostgreSQL did not accept connections within ",
          std::chrono::duration_cast<std::chrono::seconds>(options_.start_timeout).count(),
          " s; last lines of ", log_file().string(), ":\n", LogTail(20)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

absl::Status EmbeddedPostgres::EnsureDatabase() {
  if (options_.database.empty()) return absl::OkStatus();
  PGconn* conn = PQconnectdb(conninfo("postgres").c_str());
  auto done = [&] { PQfinish(conn); };
  if (PQstatus(conn) != CONNECTION_OK) {
    std::string msg = PQerrorMessage(conn);
    done();
    return absl::UnavailableError(absl::StrCat("cannot connect to the embedded cluster: ", msg));
  }
  const char* params[] = {options_.database.c_str()};
  PGresult* res = PQexecParams(conn, "SELECT 1 FROM pg_database WHERE datname = $1", 1, nullptr,
                               params, nullptr, nullptr, 0);
  bool exists = PQresultStatus(res) == PGRES_TUPLES_OK && PQntuples(res) == 1;
  PQclear(res);
  if (!exists) {
    char* ident = PQescapeIdentifier(conn, options_.database.c_str(), options_.database.size());
    std::string sql = absl::StrCat("CREATE DATABASE ", ident);
    PQfreemem(ident);
    res = PQexec(conn, sql.c_str());
    bool ok = PQresultStatus(res) == PGRES_COMMAND_OK;
    const char* state = PQresultErrorField(res, PG_DIAG_SQLSTATE);
    // 42P04 duplicate_database: another process created it meanwhile.
    if (!ok && (state == nullptr || std::string_view(state) != "42P04")) {
      std::string msg = PQresultErrorMessage(res);
      PQclear(res);
      done();
      return absl::InternalError(
          absl::StrCat("cannot create database '", options_.database, "': ", msg));
    }
    PQclear(res);
  }
  done();
  return absl::OkStatus();
}

bool EmbeddedPostgres::running() const {
  if (pid_ <= 0) return false;
  int status = 0;
  return ::waitpid(pid_, &status, WNOHANG) == 0;
}

absl::Status EmbeddedPostgres::Stop(std::chrono::milliseconds timeout) {
  if (pid_ <= 0) return absl::OkStatus();
  auto wait_exit = [this](std::chrono::milliseconds limit) {
    auto deadline = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      pid_t r = ::waitpid(pid_, &status, WNOHANG);
      if (r == pid_ || (r < 0 && errno == ECHILD)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return false;
  };
  ::kill(pid_, SIGINT);  // fast shutdown
  if (wait_exit(timeout)) {
    pid_ = 0;
    return absl::OkStatus();
  }
  ::kill(pid_, SIGQUIT);  // immediate shutdown
  if (!wait_exit(std::chrono::seconds(5))) {
    ::kill(-pid_, SIGKILL);
    wait_exit(std::chrono::seconds(5));
  }
  pid_ = 0;
  return absl::DeadlineExceededError(
      absl::StrCat("PostgreSQL did not shut down within ", timeout.count(), " ms; it was killed"));
}

namespace {

// The SysV segment id the cluster's postmaster.pid names (line 7: "KEY ID"),
// or -1.
int SharedMemoryId(const fs::path& data_dir) {
  std::istringstream in(ReadFile(data_dir / "postmaster.pid"));
  std::string line;
  for (int i = 1; i <= 7 && std::getline(in, line); ++i) {
    if (i < 7) continue;
    std::istringstream fields(line);
    long key = 0, id = -1;
    if (fields >> key >> id) return static_cast<int>(id);
  }
  return -1;
}

// How many processes have segment `id` attached (0: none, or no segment).
long Attached(int id) {
  shmid_ds ds{};
  if (id < 0 || ::shmctl(id, IPC_STAT, &ds) != 0) return 0;
  return static_cast<long>(ds.shm_nattch);
}

// SIGKILL is delivered asynchronously, and a process in uninterruptible I/O
// (a checkpoint's fsync) dies only when it returns: a restart while any
// process still has the old shared memory attached fails ("pre-existing
// shared memory block is still in use"). Waits for PostgreSQL's own
// criterion, killing `group` again meanwhile (also what the dead postmaster
// forked), bounded so that a stuck process cannot hold the caller (a restart
// then fails, and the supervisor retries it with back-off). Returns the
// processes still attached.
long KillUntilDetached(pid_t group, const fs::path& data_dir) {
  const int id = SharedMemoryId(data_dir);
  const auto started = std::chrono::steady_clock::now();
  const auto deadline = started + std::chrono::seconds(5);
  while (Attached(id) > 0 && std::chrono::steady_clock::now() < deadline) {
    ::kill(-group, SIGKILL);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const long attached = Attached(id);
  log::Info("embedded_postgres_orphans_gone")
      .Kv("attached", attached)
      .Kv("ms", std::chrono::duration_cast<std::chrono::milliseconds>(
                    std::chrono::steady_clock::now() - started)
                    .count());
  return attached;
}

}  // namespace

void EmbeddedPostgres::KillOrphans() {
  const pid_t group = pid_;
  if (group <= 0) return;
  ::kill(-group, SIGKILL);
  KillUntilDetached(group, options_.data_dir);
}

void EmbeddedPostgres::Kill() {
  if (pid_ <= 0) return;
  ::kill(-pid_, SIGKILL);  // the postmaster and every backend (one process group)
  ::kill(pid_, SIGKILL);
  int status = 0;
  while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  const pid_t group = pid_;
  pid_ = 0;
  // Backends die with the group; wait until none holds the shared memory.
  KillUntilDetached(group, options_.data_dir);
}

std::string EmbeddedPostgres::conninfo(const std::string& database) const {
  return absl::StrCat("host=", QuoteConnValue(socket_dir_), " port=", port_,
                      " user=postgres dbname=", QuoteConnValue(database));
}

std::string EmbeddedPostgres::uri() const {
  // postgresql:///DB?host=/socket/dir&port=N&user=postgres
  return absl::StrCat("postgresql:///", options_.database, "?host=", socket_dir_, "&port=", port_,
                      "&user=postgres");
}

}  // namespace roar::server
