// `roar watch [--from REVISION]`: streams changes until interrupted.
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <iostream>
#include <map>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunWatch(Args args) {
  Global g;
  int64_t from = 0;
  std::string instance;
  int64_t count = 0;
  ArgParser p("roar watch", "[--from REVISION]",
              "Streams changes (new facts, activated models, predicates, features) until\n"
              "interrupted; one line per change.");
  AddGlobal(p, g);
  p.Option("from", &from, "REVISION", "resume after this revision (0: from now on)")
      .Option("instance", &instance, "ID", "server instance the revision belongs to")
      .Option("count", &count, "N", "stop after N changes (0: never)");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  if (from < 0) return Usage(absl::InvalidArgumentError("--from must be >= 0"));
  // Signals are taken by a waiter thread (blocked everywhere else, also in the
  // threads gRPC starts later), which cancels the stream on SIGINT/SIGTERM.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGUSR1);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  auto client = MakeClient(g);
  v1::WatchAffordancesRequest req;
  req.set_from_revision(static_cast<uint64_t>(from));
  req.set_server_instance(instance);
  auto stream = client.Watch(req);
  std::atomic<bool> stopped{false};
  std::thread waiter([&] {
    int sig = 0;
    sigwait(&signals, &sig);
    if (sig != SIGUSR1) {
      stopped = true;
      stream->Cancel();
    }
  });
  static const std::map<int, const char*> kKinds = {
      {v1::CHANGE_KIND_HELLO, "hello"},       {v1::CHANGE_KIND_FACTS, "facts"},
      {v1::CHANGE_KIND_MODEL, "model"},       {v1::CHANGE_KIND_PREDICATES, "predicates"},
      {v1::CHANGE_KIND_FEATURES, "features"}, {v1::CHANGE_KIND_REMOVED, "removed"}};
  v1::AffordanceChange change;
  int64_t seen = 0;
  while (stream->Next(&change)) {
    if (g.json) {
      std::cout << roar::cli::ToJson(change) << std::endl;
    } else {
      auto kind = kKinds.find(change.kind());
      std::cout << "revision " << change.revision() << " "
                << (kind == kKinds.end() ? "change" : kind->second);
      if (change.kind() == v1::CHANGE_KIND_HELLO) {
        std::cout << " (instance " << change.server_instance() << ")";
      }
      if (!change.object().empty()) std::cout << " " << change.object();
      if (change.kind() == v1::CHANGE_KIND_FACTS) {
        std::vector<std::string> preds;
        for (const auto& a : change.affordances()) {
          preds.push_back(a.predicate().empty() ? absl::StrCat(a.action(), "/", a.role())
                                                : a.predicate());
        }
        std::cout << ": " << absl::StrJoin(preds, ", ");
      }
      if (change.kind() == v1::CHANGE_KIND_MODEL)
        std::cout << " version " << change.model_version();
      std::cout << std::endl;
    }
    if (change.kind() != v1::CHANGE_KIND_HELLO && count > 0 && ++seen >= count) {
      stopped = true;
      stream->Cancel();
    }
  }
  absl::Status s = stream->Finish();
  pthread_kill(waiter.native_handle(), SIGUSR1);
  waiter.join();
  if (stopped) return roar::cli::kExitOk;
  return s.ok() ? roar::cli::kExitOk : Fail(s);
}

const CommandRegistrar kWatch("watch", "stream changes", &RunWatch, "[--from REVISION]");

}  // namespace
}  // namespace roar::cli
