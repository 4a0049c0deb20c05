#include "roar/robot/plan_execution.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "roar/client/client.h"
#include "roar/common/status.h"
#include "roar/robot/pddl/problem_edit.h"

namespace roar::robot {
namespace {

using Clock = std::chrono::steady_clock;

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Records one `execution` observation per relied affordance of a step.
absl::Status Record(Client& client, const std::string& author, StepOutcome& outcome) {
  if (outcome.relied.empty()) return absl::OkStatus();
  v1::ObserveRequest req;
  req.set_request_id(NewRequestId());
  for (const auto& a : outcome.relied) {
    auto* o = req.add_observations();
    o->set_object(a.object);
    o->set_action(a.action);
    o->set_role(a.role);
    o->set_score(outcome.recorded_score);
    o->set_source(v1::SOURCE_EXECUTION);
    o->set_author(author);
  }
  ROAR_ASSIGN_OR_RETURN(v1::ObserveResponse resp, client.Observe(std::move(req)));
  (void)resp;
  outcome.recorded = true;
  return absl::OkStatus();
}

}  // namespace

exec::ActionCall CallOf(const pddl::PlanStep& step) {
  return exec::ActionCall{.name = step.action, .arguments = step.args};
}

absl::StatusOr<std::vector<ReliedAffordance>> ReliedAffordances(
    const pddl::Domain& domain, const std::vector<std::string>& affordances,
    const std::vector<PredicateDefinition>& predicates, const pddl::PlanStep& step) {
  if (domain.FindAction(Lower(step.action)) < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("the domain has no action ", step.action, " (step ", step.ToString(), ")"));
  }
  std::set<std::string> affordance_set;
  for (const auto& a : affordances) affordance_set.insert(Lower(a));
  std::vector<ReliedAffordance> out;
  std::set<std::pair<std::string, std::string>> seen;
  for (const auto& arg : step.args) {
    for (const auto& req : pddl::RequirementsOf(domain, {step}, arg)) {
      if (req.negated || req.args.size() != 1 || req.args[0] != arg) continue;
      if (!affordance_set.count(req.predicate)) continue;
      if (!seen.insert({arg, req.predicate}).second) continue;
      auto def = std::find_if(predicates.begin(), predicates.end(), [&](const auto& p) {
        return Lower(p.name) == req.predicate;
      });
      if (def == predicates.end()) {
        return absl::FailedPreconditionError(absl::StrCat(
            "the affordance predicate ", req.predicate, " of ", step.ToString(),
            " is not defined in ROAR (roar predicates define ACTION ROLE NAME)"));
      }
      out.push_back({.object = arg, .predicate = def->name, .action = def->action,
                     .role = def->role});
    }
  }
  return out;
}

absl::StatusOr<PlanExecutionResult> ExecutePlan(const pddl::Domain& domain,
                                                const std::vector<std::string>& affordances,
                                                const std::vector<pddl::PlanStep>& plan,
                                                const Scene& scene,
                                                const exec::ActionLibrary& library, Client* client,
                                                const PlanExecutionOptions& options) {
  auto started = Clock::now();
  bool record = options.record && client != nullptr;
  std::vector<PredicateDefinition> predicates;
  if (record) {
    ROAR_ASSIGN_OR_RETURN(std::vector<v1::Predicate> all, client->AllPredicates());
    for (const auto& p : all) {
      predicates.push_back({.name = p.name(), .action = p.action(), .role = p.role()});
    }
  }
  // What each step relies on is known before anything moves (a bad domain fails early).
  std::vector<std::vector<ReliedAffordance>> relied(plan.size());
  if (record) {
    for (size_t i = 0; i < plan.size(); ++i) {
      ROAR_ASSIGN_OR_RETURN(relied[i], ReliedAffordances(domain, affordances, predicates, plan[i]));
    }
  }
  ROAR_ASSIGN_OR_RETURN(std::unique_ptr<exec::ArmBackend> arm,
                        exec::CreateArm(options.backend, scene, options.arm));
  if (options.on_start) options.on_start(*arm);
  exec::Executor executor(library, *arm, options.executor);
  PlanExecutionResult result;
  result.completed = true;
  for (size_t i = 0; i < plan.size(); ++i) {
    StepOutcome outcome;
    outcome.step = plan[i];
    outcome.relied = relied[i];
    double sim0 = arm->time();
    auto t0 = Clock::now();
    outcome.report = executor.Execute(CallOf(plan[i]));
    outcome.wall_seconds = Since(t0);
    outcome.simulated_seconds = arm->time() - sim0;
    bool held = outcome.report.status.ok();
    outcome.recorded_score = held ? 1.0 : 0.0;
    if (record) {
      absl::Status s = Record(*client, options.author, outcome);
      if (!s.ok()) {
        return absl::Status(s.code(), absl::StrCat("recording the outcome of ",
                                                   plan[i].ToString(), ": ", s.message()));
      }
    }
    if (options.on_step) options.on_step(outcome, *arm);
    result.simulated_seconds += outcome.simulated_seconds;
    result.steps.push_back(std::move(outcome));
    if (!held) {
      result.completed = false;
      break;
    }
  }
  result.world = exec::WorldState(*arm);
  result.wall_seconds = Since(started);
  return result;
}

}  // namespace roar::robot
