// `roar substitutes OBJECT --scene A,B,...`: scene objects that can replace a missing one.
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

int RunSubstitutes(Args args) {
  Global g;
  std::string object, category;
  std::vector<std::string> scene, require;
  bool known_only = false;
  double min_score = 0.5, min_confidence = 0, min_inferred_score = std::nan("");
  int limit = 0;
  ArgParser p("roar substitutes", "OBJECT --scene OBJ,...",
              "Finds scene objects that can replace a missing one: those holding every\n"
              "predicate it holds (or --require), ranked by score x confidence.");
  AddGlobal(p, g);
  p.Positional("OBJECT", &object, "the missing object, e.g. spoon")
      .Option("scene", &scene, "OBJ,...", "the objects present in the scene")
      .Option("require", &require, "PRED,...", "required predicates (default: all of OBJECT's)")
      .Option("category", &category, "C",
              "OBJECT's category, for an OBJECT ROAR has never observed whose name the\n"
              "lexicon does not know (its predicates are then inferred from C's)")
      .Flag("known-only", &known_only, "count known facts only")
      .Option("min-score", &min_score, "X", "a predicate is held with score >= X")
      .Option("min-inferred-score", &min_inferred_score, "P",
              "an inferred predicate is held with probability >= P (default: --min-score;\n"
              "below 0.5 admits candidates, ranked last)")
      .Option("min-confidence", &min_confidence, "X", "... and confidence >= X")
      .Option("limit", &limit, "N", "at most N substitutes (0: all)");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  if (scene.empty()) return Usage(absl::InvalidArgumentError("--scene is required (see --help)"));
  v1::FindSubstitutesRequest req;
  req.set_missing_object(object);
  req.set_missing_category(category);
  for (auto& s : scene) req.add_scene_objects(s);
  for (auto& r : require) req.add_required_predicates(r);
  req.set_min_score(min_score);
  if (!std::isnan(min_inferred_score)) req.set_min_inferred_score(min_inferred_score);
  req.set_min_confidence(min_confidence);
  req.set_include_inferred(!known_only);
  req.set_limit(static_cast<uint32_t>(std::max(0, limit)));
  auto r = MakeClient(g).FindSubstitutes(req);
  if (!r.ok()) return Fail(r.status());
  if (g.json) {
    std::cout << roar::cli::ToJson(*r) << "\n";
    return roar::cli::kExitOk;
  }
  std::cout << "substitutes for " << object << " (needs "
            << absl::StrJoin(r->required_predicates(), ", ");
  if (!r->required_inferred_from().empty()) {
    std::cout << ", inferred from " << absl::StrJoin(r->required_inferred_from(), ", ")
              << " (lexicon)";
  }
  std::cout << "): " << r->substitutes_size() << "\n";
  if (r->substitutes_size() > 0) PrintMatches(r->substitutes());
  for (const auto& rej : r->rejected()) {
    std::vector<std::string> lacks;
    for (uint32_t k : rej.missing()) {
      if (k < static_cast<uint32_t>(r->required_predicates_size()))
        lacks.push_back(r->required_predicates(k));
    }
    std::cout << "  " << rej.object() << " lacks " << absl::StrJoin(lacks, ", ") << "\n";
  }
  if (!r->unmet_predicates().empty()) {
    std::cout << "no scene object holds " << absl::StrJoin(r->unmet_predicates(), ", ") << "\n";
  }
  if (!r->unknown_scene_objects().empty()) {
    std::cout << "unknown to ROAR: " << absl::StrJoin(r->unknown_scene_objects(), ", ") << "\n";
  }
  return roar::cli::kExitOk;
}

const CommandRegistrar kSubstitutes("substitutes", "scene objects that can replace OBJECT",
                                    &RunSubstitutes, "OBJECT --scene A,B,...");

}  // namespace
}  // namespace roar::cli
