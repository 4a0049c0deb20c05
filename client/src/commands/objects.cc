// `roar objects [--with PRED,...]`: the objects holding predicates, ranked (or every object).
#include <algorithm>
#include <cmath>
#include <iostream>

#include "absl/strings/str_join.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunObjects(Args args) {
  Global g;
  std::vector<std::string> with, among;
  bool known_only = false;
  double min_score = 0.5, min_confidence = 0, min_inferred_score = std::nan("");
  int limit = 0;
  std::string prefix;
  ArgParser p("roar objects", "[--with PRED,...] [--among OBJ,...]",
              "Finds the objects holding every given predicate, ranked; without --with,\n"
              "lists the objects ROAR knows.");
  AddGlobal(p, g);
  p.Option("with", &with, "PRED,...", "predicates every object must hold (e.g. cutWith)")
      .Option("among", &among, "OBJ,...", "consider only these objects")
      .Flag("known-only", &known_only, "count known facts only")
      .Option("min-score", &min_score, "X", "a predicate is held with score >= X")
      .Option("min-inferred-score", &min_inferred_score, "P",
              "an inferred predicate is held with probability >= P (default: --min-score;\n"
              "below 0.5 admits candidates, ranked last)")
      .Option("min-confidence", &min_confidence, "X", "... and confidence >= X")
      .Option("limit", &limit, "N", "at most N objects (0: all)")
      .Option("prefix", &prefix, "TEXT", "without --with: only names starting with TEXT");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  if (with.empty()) return ListEntities(g, v1::ENTITY_KIND_OBJECT, prefix);
  v1::FindObjectsRequest req;
  for (auto& w : with) req.add_predicates(w);
  for (auto& a : among) req.add_among(a);
  req.set_min_score(min_score);
  if (!std::isnan(min_inferred_score)) req.set_min_inferred_score(min_inferred_score);
  req.set_min_confidence(min_confidence);
  req.set_include_inferred(!known_only);
  req.set_limit(static_cast<uint32_t>(std::max(0, limit)));
  auto r = MakeClient(g).FindObjects(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  std::cout << r->matches_size() << " object" << (r->matches_size() == 1 ? "" : "s") << " with "
            << absl::StrJoin(with, ", ") << "\n";
  if (r->matches_size() > 0) PrintMatches(r->matches());
  if (!r->unknown_objects().empty()) {
    std::cout << "unknown to ROAR: " << absl::StrJoin(r->unknown_objects(), ", ") << "\n";
  }
  return roar::cli::kExitOk;
}

const CommandRegistrar kObjects("objects", "objects holding predicates (or all objects)",
                                &RunObjects, "[--with PRED,...]");

}  // namespace
}  // namespace roar::cli
