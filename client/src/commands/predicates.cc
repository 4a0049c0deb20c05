// `roar predicates [define ACTION ROLE NAME]`: lists or defines the planning predicates.
#include <iostream>

#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunPredicates(Args args) {
  Global g;
  std::vector<std::string> rest;
  ArgParser p("roar predicates", "[define ACTION ROLE NAME]",
              "Lists the planning predicates, or defines (renames) one: (ACTION, ROLE) -> NAME.");
  AddGlobal(p, g);
  p.Rest("ARGS", &rest, "define ACTION ROLE NAME");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  auto client = MakeClient(g);
  if (!rest.empty()) {
    if (rest[0] != "define" || rest.size() != 4) {
      return Usage(absl::InvalidArgumentError("usage: roar predicates define ACTION ROLE NAME"));
    }
    v1::DefinePredicateRequest req;
    req.mutable_predicate()->set_action(rest[1]);
    req.mutable_predicate()->set_role(rest[2]);
    req.mutable_predicate()->set_name(rest[3]);
    auto r = client.DefinePredicate(req);
    if (!r.ok()) return Fail(r.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      std::cout << (r->created() ? "defined " : "renamed to ") << rest[3] << " = (" << rest[1]
                << ", " << rest[2] << ")\n";
    }
    return roar::cli::kExitOk;
  }
  auto all = client.AllPredicates();
  if (!all.ok()) return Fail(all.status());
  if (g.json) {
    v1::ListPredicatesResponse out;
    for (auto& pr : *all) *out.add_predicates() = pr;
    std::cout << roar::cli::ToJson(out) << "\n";
    return roar::cli::kExitOk;
  }
  Table t({"predicate", "action", "role"});
  for (const auto& pr : *all) t.Add({pr.name(), pr.action(), pr.role()});
  std::cout << t.Render();
  return roar::cli::kExitOk;
}

const CommandRegistrar kPredicates("predicates", "list or define planning predicates",
                                   &RunPredicates, "[define ACTION ROLE NAME]");

}  // namespace
}  // namespace roar::cli
