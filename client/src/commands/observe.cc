// `roar observe OBJECT ACTION ROLE SCORE`: records one observation.
#include <iostream>

#include "absl/strings/str_cat.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunObserve(Args args) {
  Global g;
  std::string object, action, role, score_text, source = "manual", predicate, author = User(),
                                                request_id;
  double weight = 1;
  ArgParser p("roar observe", "OBJECT ACTION ROLE SCORE",
              "Records one observation (evidence) of an (object, action, role) cell.");
  AddGlobal(p, g);
  p.Positional("OBJECT", &object, "object")
      .Positional("ACTION", &action, "action")
      .Positional("ROLE", &role, "role (\"null\" for the action's main role)")
      .Positional("SCORE", &score_text, "score in [0, 1]")
      .Option("source", &source, "S", "manual, domain, text, execution or import")
      .Option("weight", &weight, "W", "weight > 0 of this observation")
      .Option("predicate", &predicate, "NAME",
              "define the predicate of (ACTION, ROLE) if it has none")
      .Option("author", &author, "WHO", "who observed it")
      .Option("request-id", &request_id, "ID", "idempotency key (default: a new one)");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  v1::ObserveRequest req;
  auto* o = req.add_observations();
  double score = 0;
  std::string error;
  if (!ParseUnit("SCORE", score_text, &score, &error))
    return Usage(absl::InvalidArgumentError(error));
  v1::Source src;
  if (!ParseSourceName(source, &src)) {
    return Usage(absl::InvalidArgumentError(absl::StrCat(
        "--source '", source, "' is not one of manual, domain, text, execution, import")));
  }
  o->set_object(object);
  o->set_action(action);
  o->set_role(role);
  o->set_score(score);
  o->set_weight(weight);
  o->set_source(src);
  o->set_author(author);
  o->set_predicate(predicate);
  req.set_request_id(request_id);
  auto r = MakeClient(g).Observe(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
  } else {
    std::cout << (r->replayed() ? "already stored as " : "stored as ") << r->keys(0).site() << "/"
              << r->keys(0).id() << "\n";
  }
  return roar::cli::kExitOk;
}

const CommandRegistrar kObserve("observe", "record one observation [--source S]", &RunObserve,
                                "OBJECT ACTION ROLE SCORE");

}  // namespace
}  // namespace roar::cli
