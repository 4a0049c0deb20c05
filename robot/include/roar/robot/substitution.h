// Object substitution (paper, Alg. 1) against a live ROAR server: plan from a
// prototypical problem with the affordance facts ROAR gives the objects,
// find the plan's objects missing from the scene, ask ROAR which scene
// objects hold every affordance the plan needs of each, and update the plan —
// ranking the candidates, re-validating each updated plan, and explaining
// when there is no plan.
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "roar/exec/scene.h"
#include "roar/planner/ast.h"
#include "roar/planner/plan.h"
#include "roar/planner/planner.h"

namespace roar {
class Client;
}

namespace roar::robot {

// The affordance predicates a domain declares in comment lines of the form
// `; roar:affordances cutObj cutWith ...` (so that the file stays plain PDDL
// for any other planner). Reads the domain file; NOT_FOUND if unreadable,
// INVALID_ARGUMENT if it declares none or one the domain does not define
// as a one-argument predicate.
absl::StatusOr<std::vector<std::string>> DeclaredAffordances(const std::string& domain_path,
                                                             const planner::Domain& domain);

// How substitution decides.
struct SubstitutionOptions {
  // An affordance holds when ROAR's score >= min_score ...
  double min_score = 0.5;
  // ... and its confidence >= min_confidence.
  double min_confidence = 0.0;
  // Only known facts count (no inferred affordances).
  bool known_only = false;
  // How the planner plans (and re-plans).
  planner::PlannerOptions planner;
};

// ROAR's evidence for one affordance of a candidate.
struct AffordanceEvidence {
  std::string predicate;  // ROAR's name, e.g. "cutObj"
  double score = 0;
  double confidence = 0;
  bool inferred = false;
  int64_t model_version = 0;  // when inferred by a model
  // When inferred from the lexicon (the object was never observed): the
  // object's sense ("pumpkin.n.02") and the known objects it was inferred
  // from, nearest first.
  std::string lexical_sense;
  std::vector<std::string> inferred_from;
};

// A scene object considered as a substitute.
struct Candidate {
  std::string object;
  // ROAR's rank: geometric mean of score x confidence over the required predicates.
  double rank = 0;
  std::vector<AffordanceEvidence> evidence;
  // Whether it replaced the missing object.
  bool accepted = false;
  // "the updated plan is valid", "re-planned: ...", or why it was skipped.
  std::string verdict;
};

// What substitution did for one missing object.
struct Substitution {
  std::string missing;
  // The affordance predicates the plan's steps need of it (ROAR names).
  std::vector<std::string> required;
  // The steps that use it, e.g. "cut(cucumber,knife,board)".
  std::vector<std::string> used_by;
  // Ranked candidates, best first.
  std::vector<Candidate> candidates;
  // The accepted candidate ("" if none).
  std::string chosen;
  // Required predicates that no scene object holds.
  std::vector<std::string> unmet;
};

// The outcome of planning with substitution.
struct SubstitutionResult {
  // Whether there is a plan the scene can execute.
  bool has_plan = false;
  // Why not, naming the object and the predicate (when !has_plan).
  std::string explanation;
  // The plan of the prototypical problem (empty if it has none).
  std::vector<planner::PlanStep> prototypical_plan;
  // Objects of that plan that the scene lacks.
  std::vector<std::string> missing;
  std::vector<Substitution> substitutions;
  // The plan to execute, with the substitutes (when has_plan).
  std::vector<planner::PlanStep> plan;
  // The problem it is valid for: substitutes in, ROAR's affordance facts added.
  planner::Problem problem;
  // Scene objects ROAR has never heard of.
  std::vector<std::string> unknown_scene_objects;
  // Times (seconds): fetching affordances, planning (and re-planning),
  // substitution (ROAR queries, updates, re-validation), all.
  double fetch_seconds = 0;
  double plan_seconds = 0;
  double substitution_seconds = 0;
  double total_seconds = 0;
};

// Runs Alg. 1: `problem` is the prototypical problem (without affordance
// facts), `affordances` the domain's affordance predicates, `scene` what is
// present. Errors are for what prevents deciding (server unreachable, an
// affordance predicate ROAR does not define, a bad problem); "no plan" is a
// result with its explanation.
absl::StatusOr<SubstitutionResult> PlanWithSubstitution(const planner::Domain& domain,
                                                        const std::vector<std::string>& affordances,
                                                        const planner::Problem& problem,
                                                        const exec::Scene& scene, Client& client,
                                                        const SubstitutionOptions& options = {});

// The affordance atoms a problem holds (Alg. 1 expects none in a
// prototypical problem).
std::vector<std::string> AffordanceAtomsIn(const planner::Domain& domain,
                                           const planner::Problem& problem,
                                           const std::vector<std::string>& affordances);

}  // namespace roar::robot
