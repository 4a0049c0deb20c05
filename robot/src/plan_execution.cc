#include "roar/robot/plan_execution.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "roar/client/client.h"
#include "roar/common/status.h"
#include "roar/planner/problem_edit.h"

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

// Records one `execution` observation per affordance of `outcome.evidence`, in one batch whose
// request id is the step's provenance (ROAR stores it with every observation).
absl::Status Record(Client& client, const std::string& author, StepOutcome& outcome) {
  if (outcome.evidence.empty()) return absl::OkStatus();
  v1::ObserveRequest req;
  req.set_request_id(outcome.provenance);
  for (const auto& a : outcome.evidence) {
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

// Hand orientation pointing down with the fingers closing across heading `yaw`.
std::array<double, 4> DownWithYaw(double yaw) {
  return {0, std::cos(yaw / 2), std::sin(yaw / 2), 0};
}

// The primitive an execution failed in (from the Error event), or nullptr.
const exec::Primitive* FailedPrimitive(const exec::ExecutionReport& report,
                                       const exec::ActionLibrary& library) {
  const exec::ActionDefinition* action = library.Find(report.call.name);
  if (action == nullptr || report.events.empty()) return nullptr;
  const exec::ExecutionEvent& e = report.events.back();
  if (e.primitive.empty() || e.column < 1 ||
      e.column > static_cast<int>(action->transitions.size())) {
    return nullptr;
  }
  for (const auto& p : action->transitions[e.column - 1]) {
    if (p.name == e.primitive) return &p;
  }
  return nullptr;
}

std::string RowPhrase(const exec::ExecutionReport& r, int row) {
  return absl::StrCat(exec::RowName(row), " (", r.roles[static_cast<int>(exec::kRowRoles[row][0])],
                      "-", r.roles[static_cast<int>(exec::kRowRoles[row][1])], ") expected ",
                      std::string(1, exec::RelationChar(r.error_expected[row])), ", observed ",
                      std::string(1, exec::RelationChar(r.error_observed[row])));
}

}  // namespace

std::string_view FailureKindName(FailureKind kind) {
  switch (kind) {
    case FailureKind::kNone:
      return "none";
    case FailureKind::kUnreachable:
      return "unreachable";
    case FailureKind::kLostGrasp:
      return "lost grasp";
    case FailureKind::kUnexpectedState:
      return "unexpected state";
    case FailureKind::kObjectFailed:
      return "object failed";
    case FailureKind::kToolFailed:
      return "tool failed";
    case FailureKind::kOther:
      return "other";
  }
  return "?";
}

bool IsAffordanceFailure(FailureKind kind) {
  return kind == FailureKind::kObjectFailed || kind == FailureKind::kToolFailed;
}

StepFailure ClassifyFailure(const exec::ExecutionReport& report, const exec::ActionLibrary& library,
                            const std::vector<ReliedAffordance>& relied) {
  StepFailure f;
  const absl::Status& s = report.status;
  if (s.ok()) return f;
  f.cause = std::string(s.message());
  if (s.code() == absl::StatusCode::kFailedPrecondition) {
    f.kind = FailureKind::kUnexpectedState;
    f.cause = absl::StrCat("the world was not as the step begins: ", s.message());
    return f;
  }
  if (s.code() != absl::StatusCode::kAborted || report.error_column <= 0) {
    f.kind = FailureKind::kOther;
    return f;
  }
  std::vector<int> rows = exec::MismatchedRows(report.error_expected, report.error_observed);
  const exec::Primitive* prim = FailedPrimitive(report, library);
  std::string during = prim != nullptr ? absl::StrCat(" (during ", prim->name, ")") : "";
  std::string during_bare = prim != nullptr ? absl::StrCat(", ", prim->name) : "";
  auto is_tool = [&](const std::string& object) {
    return std::any_of(relied.begin(), relied.end(), [&](const ReliedAffordance& a) {
      return a.object == object && a.role == "with";
    });
  };
  // What the primary acts on did not come apart (a knife that slid over the cucumber to the
  // board): the primary did not do its part.
  if (report.unparted) {
    const std::string& acting = report.roles[static_cast<int>(exec::Role::kPrimary)];
    const std::string& parted = report.roles[static_cast<int>(*report.unparted)];
    f.kind = is_tool(acting) ? FailureKind::kToolFailed : FailureKind::kObjectFailed;
    f.object = acting;
    f.cause = absl::StrCat("the ", acting, " (primary) did not part the ", parted, " (column ",
                           report.error_column, during_bare, ")");
    return f;
  }
  // The manipulator's rows: a contact of the hand that went away is a lost grasp, one that
  // appeared is the hand meeting something it should not.
  for (int r : rows) {
    if (exec::kRowRoles[r][0] != exec::Role::kManipulator) continue;
    const std::string& object = report.roles[static_cast<int>(exec::kRowRoles[r][1])];
    if (report.error_expected[r] == exec::Relation::kTouching &&
        report.error_observed[r] == exec::Relation::kNotTouching) {
      f.kind = FailureKind::kLostGrasp;
      f.object = object;
      f.cause = absl::StrCat("the hand lost the ", object, during, ": ", RowPhrase(report, r));
      return f;
    }
  }
  for (int r : rows) {
    if (exec::kRowRoles[r][0] != exec::Role::kManipulator) continue;
    f.kind = FailureKind::kUnexpectedState;
    f.cause = absl::StrCat("the hand met what it should not", during, ": ", RowPhrase(report, r));
    return f;
  }
  std::vector<std::string> phrases;
  for (int r : rows) phrases.push_back(RowPhrase(report, r));
  // Between objects: while the primitive that is to bring about the next column runs (a guarded
  // `until` or a `through` motion), the object whose role is in every differing row did not do
  // its part; while approaching or retreating (`stay`, `after`) the world changed by itself.
  bool acting = prim != nullptr &&
                (prim->expect == exec::Expect::kUntil || prim->expect == exec::Expect::kThrough);
  if (!acting || rows.empty()) {
    f.kind = FailureKind::kUnexpectedState;
    f.cause = absl::StrCat("the world changed while the step was not changing it", during, ": ",
                           absl::StrJoin(phrases, "; "));
    return f;
  }
  for (exec::Role role : {exec::Role::kPrimary, exec::Role::kSecondary, exec::Role::kSupport}) {
    bool in_all = std::all_of(rows.begin(), rows.end(), [&](int r) {
      return exec::kRowRoles[r][0] == role || exec::kRowRoles[r][1] == role;
    });
    const std::string& object = report.roles[static_cast<int>(role)];
    if (!in_all || object.empty()) continue;
    f.kind = is_tool(object) ? FailureKind::kToolFailed : FailureKind::kObjectFailed;
    f.object = object;
    f.cause = absl::StrCat("the ", object, " (", std::string(exec::RoleName(role)),
                           ") did not do its part", during, ": ", absl::StrJoin(phrases, "; "));
    return f;
  }
  f.kind = FailureKind::kUnexpectedState;
  f.cause = absl::StrCat("several objects did not behave as expected", during, ": ",
                         absl::StrJoin(phrases, "; "));
  return f;
}

std::string Unreachable(const exec::ArmBackend& arm, const std::string& object) {
  if (object == arm.manipulator()) return "";
  auto info = arm.Object(object);
  if (!info.ok() || info->fixed) return "";
  exec::Vec3 top = {0.5 * (info->min[0] + info->max[0]), 0.5 * (info->min[1] + info->max[1]),
                    info->max[2]};
  std::vector<std::pair<std::string, exec::Vec3>> poses = {
      {"above it", {top[0], top[1], top[2] + 0.1}}};
  if (info->graspable) {
    poses.push_back(
        {"above its grasp point", {info->grasp[0], info->grasp[1], info->grasp[2] + 0.1}});
    poses.push_back({"at its grasp point", info->grasp});
  }
  for (const auto& [where, position] : poses) {
    // The gripper points down across the object; it is symmetric, so either of the two
    // headings across will do.
    std::string why;
    for (double yaw : {info->yaw, info->yaw + M_PI}) {
      exec::Pose pose;
      pose.position = position;
      pose.orientation = DownWithYaw(yaw);
      auto r = arm.CheckReach(pose);
      if (!r.ok()) return "";  // a backend that cannot tell
      if (r->reachable) {
        why.clear();
        break;
      }
      if (why.empty()) why = r->reason;
    }
    if (!why.empty()) return absl::StrCat(why, " (", where, ")");
  }
  return "";
}

exec::ActionCall CallOf(const planner::PlanStep& step) {
  return exec::ActionCall{.name = step.action, .arguments = step.args};
}

absl::StatusOr<std::vector<ReliedAffordance>> ReliedAffordances(
    const planner::Domain& domain, const std::vector<std::string>& affordances,
    const std::vector<PredicateDefinition>& predicates, const planner::PlanStep& step) {
  if (domain.FindAction(Lower(step.action)) < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("the domain has no action ", step.action, " (step ", step.ToString(), ")"));
  }
  std::set<std::string> affordance_set;
  for (const auto& a : affordances) affordance_set.insert(Lower(a));
  std::vector<ReliedAffordance> out;
  std::set<std::pair<std::string, std::string>> seen;
  for (const auto& arg : step.args) {
    for (const auto& req : planner::RequirementsOf(domain, {step}, arg)) {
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

absl::StatusOr<PlanExecutionResult> ExecutePlan(const planner::Domain& domain,
                                                const std::vector<std::string>& affordances,
                                                const std::vector<planner::PlanStep>& plan,
                                                const exec::Scene& scene,
                                                const exec::ActionLibrary& library, Client* client,
                                                const PlanExecutionOptions& options) {
  auto started = Clock::now();
  ROAR_ASSIGN_OR_RETURN(std::unique_ptr<exec::ArmBackend> arm,
                        exec::CreateArm(options.backend, scene, options.arm));
  if (options.on_start) options.on_start(*arm);
  ROAR_ASSIGN_OR_RETURN(PlanExecutionResult result,
                        ExecutePlanOn(*arm, domain, affordances, plan, library, client, options));
  result.wall_seconds = Since(started);
  return result;
}

absl::StatusOr<PlanExecutionResult> ExecutePlanOn(
    exec::ArmBackend& arm, const planner::Domain& domain,
    const std::vector<std::string>& affordances, const std::vector<planner::PlanStep>& plan,
    const exec::ActionLibrary& library, Client* client, const PlanExecutionOptions& options) {
  auto started = Clock::now();
  bool record = options.record && client != nullptr;
  std::vector<PredicateDefinition> predicates;
  if (client != nullptr) {
    ROAR_ASSIGN_OR_RETURN(std::vector<v1::Predicate> all, client->AllPredicates());
    for (const auto& p : all) {
      predicates.push_back({.name = p.name(), .action = p.action(), .role = p.role()});
    }
  }
  // What each step relies on is known before anything moves (a bad domain fails early).
  std::vector<std::vector<ReliedAffordance>> relied(plan.size());
  if (client != nullptr) {
    for (size_t i = 0; i < plan.size(); ++i) {
      ROAR_ASSIGN_OR_RETURN(relied[i], ReliedAffordances(domain, affordances, predicates, plan[i]));
    }
  }
  std::string run_id = options.run_id.empty() ? NewRequestId() : options.run_id;
  exec::Executor executor(library, arm, options.executor);
  PlanExecutionResult result;
  result.completed = true;
  for (size_t i = 0; i < plan.size(); ++i) {
    StepOutcome outcome;
    outcome.step = plan[i];
    outcome.relied = relied[i];
    outcome.attempt = options.attempt;
    outcome.index = static_cast<int>(i) + 1;
    outcome.provenance =
        absl::StrCat("roar-robot run ", run_id, " attempt ", options.attempt, " step ", i + 1, "/",
                     plan.size(), " ", CallOf(plan[i]).ToString())
            .substr(0, 200);
    for (const auto& arg : plan[i].args) {
      if (auto info = arm.Object(arg); info.ok())
        outcome.start_grasp.emplace_back(arg, info->grasp);
    }
    double sim0 = arm.time();
    auto t0 = Clock::now();
    // Every pose the step needs must be reachable before anything moves.
    if (options.check_reach) {
      for (const auto& arg : plan[i].args) {
        std::string why = Unreachable(arm, arg);
        if (why.empty()) continue;
        outcome.failure = {FailureKind::kUnreachable, arg,
                           absl::StrCat("the ", arg, " is unreachable: ", why)};
        outcome.report.call = CallOf(plan[i]);
        outcome.report.status = absl::FailedPreconditionError(
            absl::StrCat(CallOf(plan[i]).ToString(), ": pre-check: ", outcome.failure.cause));
        break;
      }
    }
    if (outcome.failure.kind == FailureKind::kNone) {
      outcome.report = executor.Execute(CallOf(plan[i]));
      outcome.failure = ClassifyFailure(outcome.report, library, outcome.relied);
    }
    outcome.wall_seconds = Since(t0);
    outcome.simulated_seconds = arm.time() - sim0;
    bool held = outcome.report.status.ok();
    outcome.recorded_score = held ? 1.0 : 0.0;
    if (held) {
      outcome.evidence = outcome.relied;
    } else if (IsAffordanceFailure(outcome.failure.kind)) {
      // Only the blamed object's affordances in this action.
      for (const auto& a : outcome.relied) {
        if (a.object == outcome.failure.object) outcome.evidence.push_back(a);
      }
    }
    if (record) {
      absl::Status s = Record(*client, options.author, outcome);
      if (!s.ok()) {
        return absl::Status(s.code(), absl::StrCat("recording the outcome of ",
                                                   plan[i].ToString(), ": ", s.message()));
      }
    }
    if (options.on_step) options.on_step(outcome, arm);
    result.simulated_seconds += outcome.simulated_seconds;
    StepFailure failure = outcome.failure;
    result.steps.push_back(std::move(outcome));
    if (!held) {
      result.completed = false;
      result.failure = failure;
      break;
    }
  }
  result.world = exec::WorldState(arm);
  result.wall_seconds = Since(started);
  return result;
}

}  // namespace roar::robot
