// `roar score OBJECT ACTION ROLE`: score, confidence and provenance of one cell.
#include <iostream>

#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunScore(Args args) {
  Global g;
  std::string object, action, role;
  bool known_only = false;
  ArgParser p("roar score", "OBJECT ACTION ROLE",
              "Score, confidence and provenance of one (object, action, role) cell.");
  AddGlobal(p, g);
  p.Positional("OBJECT", &object, "object")
      .Positional("ACTION", &action, "action")
      .Positional("ROLE", &role, "role (\"null\" for the action's main role)")
      .Flag("known-only", &known_only, "ignore inferred scores");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  v1::ScoreRelationsRequest req;
  auto* c = req.add_cells();
  c->set_object(object);
  c->set_action(action);
  c->set_role(role);
  req.set_include_inferred(!known_only);
  auto r = MakeClient(g).ScoreRelations(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  const auto& s = r->scores(0);
  Table t({"object", "action", "role", "predicate", "score", "confidence", "provenance"});
  t.Add({object, action, role, s.predicate().empty() ? "-" : s.predicate(), Fixed(s.score()),
         Fixed(s.confidence()), Provenance(s.provenance(), s.model_version())});
  std::cout << t.Render();
  return roar::cli::kExitOk;
}

const CommandRegistrar kScore("score", "score, confidence, provenance of one cell", &RunScore,
                              "OBJECT ACTION ROLE");

}  // namespace
}  // namespace roar::cli
