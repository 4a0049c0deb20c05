// `roar sites list|add|remove|resume`: the site's peers (PostgreSQL logical replication).
#include <iostream>

#include "absl/strings/str_cat.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

// The failure of a site administration call; a deadline passed says that
// the server may still finish it.
int FailAdmin(const absl::Status& status, const std::string& what) {
  if (status.code() == absl::StatusCode::kDeadlineExceeded) {
    std::cerr << "roar: gave up waiting for the server to " << what
              << "; it may still finish: see `roar sites list` (running the same command again "
                 "is safe)\n";
  }
  return Fail(status);
}

int RunSites(Args args) {
  Global g;
  std::vector<std::string> rest;
  std::string dsn;
  const char* usage = "list | add NAME --dsn URI | remove NAME | resume NAME";
  ArgParser p("roar sites", usage,
              "This site's peers: the sites whose evidence it receives by PostgreSQL logical\n"
              "replication. `add` checks the peer, creates its replication slot and subscribes\n"
              "(copying its evidence; adding it again with the same DSN changes nothing);\n"
              "`list` shows each subscription's state, lag and current error, and warnings;\n"
              "`resume` restarts a subscription stopped on a row it could not apply, once the\n"
              "cause is fixed; `remove` unsubscribes (what was received stays).");
  AddGlobal(p, g);
  p.Rest("ARGS", &rest, "list, add NAME, remove NAME or resume NAME")
      .Option("dsn", &dsn, "URI",
              "add: the peer's database, as user roar_replication with its password");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  auto client = MakeClient(g);
  const std::string verb = rest.empty() ? "list" : rest[0];
  if (verb == "add") {
    if (rest.size() != 2 || dsn.empty()) {
      return Usage(absl::InvalidArgumentError("usage: roar sites add NAME --dsn URI"));
    }
    v1::AddSiteRequest req;
    req.set_name(rest[1]);
    req.set_dsn(dsn);
    auto r = client.AddSite(req);
    if (!r.ok()) return FailAdmin(r.status(), "subscribe to site " + rest[1]);
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << "subscribed to site " << r->name() << " (" << r->state() << ", slot "
                << r->slot() << ")\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb == "resume") {
    if (rest.size() != 2) return Usage(absl::InvalidArgumentError("usage: roar sites resume NAME"));
    v1::ResumeSiteRequest req;
    req.set_name(rest[1]);
    auto r = client.ResumeSite(req);
    if (!r.ok()) return FailAdmin(r.status(), "resume site " + rest[1]);
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << "resumed site " << r->name() << " (" << r->state() << ")\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb == "remove") {
    if (rest.size() != 2) return Usage(absl::InvalidArgumentError("usage: roar sites remove NAME"));
    v1::RemoveSiteRequest req;
    req.set_name(rest[1]);
    auto r = client.RemoveSite(req);
    if (!r.ok()) return FailAdmin(r.status(), "remove site " + rest[1]);
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << "removed site " << rest[1];
      if (!r->slot_dropped() && !r->slot().empty()) {
        std::cout << " (its replication slot " << r->slot()
                  << " could not be dropped on the peer; drop it there: SELECT "
                     "pg_drop_replication_slot('"
                  << r->slot() << "'))";
      }
      std::cout << "\n";
    }
    return roar::cli::kExitOk;
  }
  if (verb != "list" || rest.size() > 1) {
    return Usage(absl::InvalidArgumentError(absl::StrCat("usage: roar sites ", usage)));
  }
  auto r = client.ListSites();
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  std::cout << "site " << r->site() << ": " << r->sites_size() << " peer"
            << (r->sites_size() == 1 ? "" : "s") << "\n";
  Table t({"peer", "state", "lag bytes", "last message s", "errors", "error"});
  for (const auto& s : r->sites()) {
    t.Add({s.name(), s.state(), s.lag_bytes() < 0 ? "?" : std::to_string(s.lag_bytes()),
           s.seconds_since_last_message() < 0 ? "-" : Fixed(s.seconds_since_last_message(), 1),
           std::to_string(s.apply_errors() + s.sync_errors()), s.last_error()});
  }
  if (!t.empty()) std::cout << t.Render();
  for (const auto& s : r->sites()) {
    if (s.resume_command().empty()) continue;
    std::cout << s.name() << " is " << s.state()
              << "; once the cause is fixed: " << s.resume_command() << "  (SQL: " << s.resume_sql()
              << ")\n";
  }
  for (const auto& w : r->warnings()) std::cout << "warning: " << w << "\n";
  return roar::cli::kExitOk;
}

const CommandRegistrar kSites("sites", "peer sites (logical replication)", &RunSites,
                              "list|add|remove|resume NAME");

}  // namespace
}  // namespace roar::cli
