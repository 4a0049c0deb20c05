// `roar import FILE.csv`: imports observations from a CSV file, at most once each.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunImport(Args args) {
  Global g;
  std::string file, source = "import", author = User();
  int batch = 500;
  ArgParser p("roar import", "FILE.csv",
              "Imports observations from a CSV file with a header line naming its columns:\n"
              "object, action, preposition (or role), score, and optionally predicate,\n"
              "weight, source. Importing the same file again stores nothing new.");
  AddGlobal(p, g);
  p.Positional("FILE", &file, "the CSV file")
      .Option("source", &source, "S", "source of rows without a source column")
      .Option("author", &author, "WHO", "author of the observations")
      .Option("batch", &batch, "N", "observations per request");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  if (batch < 1) return Usage(absl::InvalidArgumentError("--batch must be at least 1"));
  v1::Source default_source;
  if (!ParseSourceName(source, &default_source)) {
    return Usage(absl::InvalidArgumentError(absl::StrCat("--source '", source, "' is unknown")));
  }
  std::string contents;
  auto records = roar::cli::ReadCsv(file, &contents);
  if (!records.ok()) return Fail(records.status());
  if (records->empty()) return Fail(absl::InvalidArgumentError(absl::StrCat(file, ": empty file")));
  std::map<std::string, int> col;
  const auto& header = records->front();
  for (size_t i = 0; i < header.fields.size(); ++i) {
    std::string name = header.fields[i];
    for (auto& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    if (name == "role") name = "preposition";
    static const std::set<std::string> kKnown = {"object", "action", "preposition", "predicate",
                                                 "score",  "weight", "source"};
    if (!kKnown.count(name)) {
      return Fail(absl::InvalidArgumentError(absl::StrCat(
          file, ":", header.line, ": unknown column '", header.fields[i],
          "' (expected object, action, preposition or role, score, predicate, weight, source)")));
    }
    col[name] = static_cast<int>(i);
  }
  for (const char* required : {"object", "action", "preposition", "score"}) {
    if (!col.count(required)) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat(file, ":", header.line, ": missing column '", required, "'")));
    }
  }
  std::vector<v1::Observation> obs;
  std::vector<int> lines;
  for (size_t r = 1; r < records->size(); ++r) {
    const auto& rec = (*records)[r];
    auto get = [&](const char* name) -> std::string {
      auto it = col.find(name);
      if (it == col.end() || it->second >= static_cast<int>(rec.fields.size())) return "";
      return rec.fields[it->second];
    };
    if (rec.fields.size() != header.fields.size()) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat(file, ":", rec.line, ": ", rec.fields.size(), " fields, the header has ",
                       header.fields.size())));
    }
    v1::Observation o;
    o.set_object(get("object"));
    o.set_action(get("action"));
    o.set_role(get("preposition"));
    for (const auto& [field, value] : {std::pair<const char*, std::string>{"object", o.object()},
                                       {"action", o.action()},
                                       {"preposition", o.role()}}) {
      if (value.empty()) {
        return Fail(
            absl::InvalidArgumentError(absl::StrCat(file, ":", rec.line, ": empty ", field)));
      }
    }
    double score = 0;
    std::string error;
    if (!ParseUnit("score", get("score"), &score, &error)) {
      return Fail(absl::InvalidArgumentError(absl::StrCat(file, ":", rec.line, ": ", error)));
    }
    o.set_score(score);
    if (std::string w = get("weight"); !w.empty()) {
      char* end = nullptr;
      double v = std::strtod(w.c_str(), &end);
      if (end != w.c_str() + w.size() || !std::isfinite(v) || v <= 0) {
        return Fail(absl::InvalidArgumentError(
            absl::StrCat(file, ":", rec.line, ": weight '", w, "' is not a number > 0")));
      }
      o.set_weight(v);
    }
    v1::Source src = default_source;
    if (std::string s = get("source"); !s.empty() && !ParseSourceName(s, &src)) {
      return Fail(absl::InvalidArgumentError(
          absl::StrCat(file, ":", rec.line, ": source '", s, "' is unknown")));
    }
    o.set_source(src);
    o.set_predicate(get("predicate"));
    o.set_author(author);
    obs.push_back(std::move(o));
    lines.push_back(rec.line);
  }
  // A batch is one transaction; a large one under load needs more than the
  // default 5 s.
  auto client = MakeClient(g, kDefaultTimeoutMs + 2 * static_cast<int64_t>(batch));
  uint64_t hash = roar::cli::Fnv1a(contents + "\n" + source);
  size_t stored = 0, replayed = 0;
  size_t batches = (obs.size() + batch - 1) / batch;
  for (size_t b = 0; b < batches; ++b) {
    v1::ObserveRequest req;
    char id[64];
    std::snprintf(id, sizeof id, "import-%016llx-%zu", static_cast<unsigned long long>(hash), b);
    req.set_request_id(id);
    size_t begin = b * batch, end = std::min(obs.size(), begin + batch);
    for (size_t i = begin; i < end; ++i) *req.add_observations() = obs[i];
    auto r = client.Observe(req);
    // The server may have stored a batch it answered too late: sending it
    // again with its request id stores it at most once.
    for (int again = 0; again < 2 && r.status().code() == absl::StatusCode::kDeadlineExceeded;
         ++again) {
      std::cerr << "roar: batch " << b + 1 << " of " << batches
                << " timed out (the server may still store it); sending it again\n";
      r = client.Observe(req);
    }
    if (!r.ok()) {
      std::string msg(r.status().message());
      // Name the file line of an observation the server rejected.
      if (auto pos = msg.find("observations["); pos != std::string::npos) {
        size_t idx = std::strtoul(msg.c_str() + pos + 13, nullptr, 10);
        if (begin + idx < lines.size()) {
          return Fail(absl::Status(r.status().code(),
                                   absl::StrCat(file, ":", lines[begin + idx], ": ", msg)));
        }
      }
      std::cerr << "roar: " << stored + replayed << " of " << obs.size()
                << " observations were stored before the error\n";
      return Fail(r.status());
    }
    (r->replayed() ? replayed : stored) += end - begin;
    if (batches > 1) {
      std::cerr << "imported " << end << "/" << obs.size() << " observations\r" << std::flush;
    }
  }
  if (batches > 1) std::cerr << "\n";
  if (g.json) {
    std::cout << "{\"file\":\"" << file << "\",\"observations\":" << obs.size()
              << ",\"stored\":" << stored << ",\"already_stored\":" << replayed << "}\n";
  } else {
    std::cout << "imported " << obs.size() << " observations from " << file << " (" << stored
              << " new, " << replayed << " already stored)\n";
  }
  return roar::cli::kExitOk;
}

const CommandRegistrar kImport("import",
                               "import observations (object,action,preposition,predicate,score)",
                               &RunImport, "FILE.csv");

}  // namespace
}  // namespace roar::cli
