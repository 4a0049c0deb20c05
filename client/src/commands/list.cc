// `roar list objects|actions|roles`: entity names.
#include "absl/strings/str_cat.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunList(Args args) {
  Global g;
  std::string kind, prefix;
  ArgParser p("roar list", "objects|actions|roles [--prefix TEXT]", "Lists entity names.");
  AddGlobal(p, g);
  p.Positional("KIND", &kind, "objects, actions or roles")
      .Option("prefix", &prefix, "TEXT", "only names starting with TEXT");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  if (kind == "objects") return ListEntities(g, v1::ENTITY_KIND_OBJECT, prefix);
  if (kind == "actions") return ListEntities(g, v1::ENTITY_KIND_ACTION, prefix);
  if (kind == "roles") return ListEntities(g, v1::ENTITY_KIND_ROLE, prefix);
  return Usage(absl::InvalidArgumentError(
      absl::StrCat("unknown kind '", kind, "' (objects, actions or roles)")));
}

const CommandRegistrar kList("list", "entity names", &RunList, "objects|actions|roles");

}  // namespace
}  // namespace roar::cli
