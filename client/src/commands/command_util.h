// What the commands of roar share: the global options and the client they make, failure
// reports, and how sources, provenance and matches are printed.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "absl/status/status.h"
#include "roar/client/client.h"
#include "roar/common/args.h"

namespace roar::cli {

// Errors of every command start with "roar: ".
inline constexpr const char* kProgram = "roar";

// A command's arguments (without the command name).
using Args = std::span<const std::string>;

// Deadline of each call without --timeout-ms.
inline constexpr int64_t kDefaultTimeoutMs = 5000;

// The options every command takes (they may come before the command too).
struct Global {
  std::string server = "127.0.0.1:50051";
  bool json = false;
  // 0: each command's default (kDefaultTimeoutMs; longer for those that wait
  // on peers or write large batches).
  int64_t timeout_ms = 0;
  std::string token_file;
  bool tls = false;
  std::string tls_ca, tls_cert, tls_key, tls_server_name;
};

// Declares the global options (--server, --json, --timeout-ms, --token-file, --tls-*) on `p`.
void AddGlobal(ArgParser& p, Global& g);

// A client of the server; its calls' deadline is --timeout-ms, or `default_ms` without it.
// An unreadable --token-file or --tls-* file exits 2 naming it.
roar::Client MakeClient(const Global& g, int64_t default_ms = kDefaultTimeoutMs);

// Prints "roar: MESSAGE" and returns the exit code of the status (ExitCodeFor).
int Fail(const absl::Status& status);

// Prints "roar: MESSAGE" and returns kExitUsage.
int Usage(const absl::Status& status);

// "USER@HOST", the default author of observations.
std::string User();

// The name of a source ("manual", "import", ...), "?" for none.
const char* SourceName(roar::v1::Source s);
// The source called `name`; false if there is none.
bool ParseSourceName(const std::string& name, roar::v1::Source* out);

// "known", "inferred (model N)" or "unknown".
std::string Provenance(roar::v1::Provenance p, int64_t model);

// "import x2, manual x1": the sources of a cell's evidence.
std::string Evidence(const roar::v1::EvidenceSummary& e);

// Parses a number in [0, 1]; false with `error` naming `field` when `text` is not one.
bool ParseUnit(const std::string& field, const std::string& text, double* out, std::string* error);

// Prints ranked matches as a table (object, rank, evidence).
void PrintMatches(const google::protobuf::RepeatedPtrField<roar::v1::ObjectMatch>& matches);

// Prints every entity name of `kind` starting with `prefix` (all pages); the exit code.
int ListEntities(Global& g, roar::v1::EntityKind kind, const std::string& prefix);

}  // namespace roar::cli
