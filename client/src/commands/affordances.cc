// `roar affordances OBJECT`: every affordance ROAR has for an object.
#include <cmath>
#include <iostream>

#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunAffordances(Args args) {
  Global g;
  v1::GetAffordancesRequest req;
  std::string object;
  bool known_only = false;
  double min_score = std::nan(""), min_confidence = 0;
  ArgParser p("roar affordances", "OBJECT [--known-only]",
              "Lists every affordance ROAR has for an object: known facts first, then the\n"
              "active model's predictions.");
  AddGlobal(p, g);
  p.Positional("OBJECT", &object, "the object, e.g. banana")
      .Flag("known-only", &known_only, "leave out inferred affordances")
      .Option("min-score", &min_score, "X",
              "only scores >= X (default: every fact, and predictions >= 0.5; below 0.5 the\n"
              "candidates are listed too)")
      .Option("min-confidence", &min_confidence, "X", "only confidences >= X");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  req.set_object(object);
  req.set_include_inferred(!known_only);
  if (!std::isnan(min_score)) req.set_min_score(min_score);
  req.set_min_confidence(min_confidence);
  auto r = MakeClient(g).GetAffordances(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  Table t({"action", "role", "predicate", "score", "confidence", "provenance", "evidence"});
  for (const auto& a : r->affordances()) {
    t.Add({a.action(), a.role(), a.predicate().empty() ? "-" : a.predicate(), Fixed(a.score()),
           Fixed(a.confidence()), Provenance(a.provenance(), a.model_version()),
           Evidence(a.evidence())});
  }
  std::cout << r->object() << ": " << r->affordances_size() << " affordance"
            << (r->affordances_size() == 1 ? "" : "s") << "\n";
  if (!t.empty()) std::cout << t.Render();
  return roar::cli::kExitOk;
}

const CommandRegistrar kAffordances("affordances", "every affordance of an object", &RunAffordances,
                                    "OBJECT [--known-only]");

}  // namespace
}  // namespace roar::cli
