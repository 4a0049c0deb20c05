// The closed loop of `roar-robot run`: perceive, plan with substitution, execute with
// pre-checks, classify failures and recover, check the goal.
#include "roar/robot/closed_loop.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <map>
#include <set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "roar/client/client.h"
#include "roar/common/status.h"
#include "roar/planner/planner.h"
#include "roar/planner/problem_edit.h"
#include "roar/planner/validator.h"

namespace roar::robot {
namespace {

using Clock = std::chrono::steady_clock;

// Simulated seconds the world is left to settle after a failed step, before it is perceived.
constexpr double kSettleSeconds = 1.0;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A straight line from `from` to `to` in `seconds`, minimum-jerk timed, one pose per control
// step, at the orientation `q`.
std::vector<exec::Pose> Line(const exec::Vec3& from, const exec::Vec3& to,
                             const std::array<double, 4>& q, double seconds, double dt) {
  int n = std::max(1, static_cast<int>(std::lround(seconds / dt)));
  std::vector<exec::Pose> out;
  for (int i = 1; i <= n; ++i) {
    double u = static_cast<double>(i) / n;
    double s = u * u * u * (10 - 15 * u + 6 * u * u);
    exec::Pose p;
    for (int k = 0; k < 3; ++k) p.position[k] = from[k] + s * (to[k] - from[k]);
    p.orientation = q;
    out.push_back(p);
  }
  return out;
}

// The scene without the excluded objects.
exec::Scene Without(const exec::Scene& scene, const std::map<std::string, std::string>& excluded) {
  exec::Scene out = scene;
  out.objects.clear();
  for (const auto& o : scene.objects) {
    if (!excluded.count(Lower(o.name))) out.objects.push_back(o);
  }
  return out;
}

// `problem` plus the atoms of unperceived predicates the executed steps brought about.
planner::Problem WithAchieved(const planner::Domain& domain, planner::Problem problem,
                              const std::set<NamedAtom>& achieved) {
  for (const auto& a : achieved)
    (void)planner::AddInitialAtom(domain, &problem, a.predicate, a.args);
  return problem;
}

}  // namespace

absl::Status PutBack(exec::ArmBackend& arm, const exec::Vec3& grasp) {
  if (!arm.Held()) return absl::OkStatus();
  double dt = arm.control_period();
  exec::Pose hand = arm.HandPose();
  exec::Vec3 here = hand.position;
  double clear = std::max(here[2], grasp[2]) + 0.12;
  exec::Vec3 up = {here[0], here[1], clear};
  exec::Vec3 over = {grasp[0], grasp[1], clear};
  exec::Vec3 down = {grasp[0], grasp[1], grasp[2] + 0.01};
  std::vector<exec::Pose> path = Line(here, up, hand.orientation, 0.6, dt);
  for (auto& p : Line(up, over, hand.orientation, 1.0, dt)) path.push_back(p);
  for (auto& p : Line(over, down, hand.orientation, 0.6, dt)) path.push_back(p);
  ROAR_RETURN_IF_ERROR(arm.Follow(path, nullptr, {}));
  ROAR_RETURN_IF_ERROR(arm.Release(nullptr, {}));
  std::vector<exec::Pose> lift = Line(down, over, hand.orientation, 0.5, dt);
  return arm.Follow(lift, nullptr, {});
}

absl::StatusOr<TaskResult> RunTask(const planner::Domain& domain,
                                   const std::vector<std::string>& affordances,
                                   const planner::Problem& problem, const exec::Scene& scene,
                                   const StateMapping& mapping, const exec::ActionLibrary& library,
                                   Client& client, const TaskOptions& options) {
  auto started = Clock::now();
  TaskResult result;
  const PlanExecutionOptions& exec_options = options.execution;
  ROAR_ASSIGN_OR_RETURN(std::unique_ptr<exec::ArmBackend> arm,
                        exec::CreateArm(exec_options.backend, scene, exec_options.arm));
  if (exec_options.on_start) exec_options.on_start(*arm);
  double sim_start = arm->time();
  std::string run_id = exec_options.run_id.empty() ? NewRequestId() : exec_options.run_id;
  std::vector<std::string> world_names;
  for (const auto& n : arm->objects()) world_names.push_back(Lower(n));

  std::map<std::string, std::string> excluded;  // object -> why
  std::map<std::string, int> lost_grasps;
  std::set<NamedAtom> achieved;  // unperceived atoms the executed steps brought about
  planner::Problem last_problem = problem;
  std::vector<planner::PlanStep> last_done;  // steps of the last plan that held
  int max_attempts = std::max(1, options.max_attempts);

  for (int number = 1; number <= max_attempts; ++number) {
    Attempt attempt;
    attempt.number = number;
    PerceivedState perceived = Perceive(*arm, mapping);
    // Before planning: every movable object must be reachable, else it counts as missing.
    if (exec_options.check_reach) {
      for (const auto& name : arm->objects()) {
        if (excluded.count(Lower(name))) continue;
        std::string why = Unreachable(*arm, name);
        if (!why.empty()) excluded[Lower(name)] = absl::StrCat("unreachable: ", why);
      }
    }
    planner::Problem prototypical = WithAchieved(domain, problem, achieved);
    if (number == 1) {
      attempt.disagreements = CompareWithProblem(domain, prototypical, perceived, mapping);
    }
    // Plan; when there is none before anything moved, problem objects the world has elsewhere
    // than the problem says (displaced) are treated as missing too, one round for all of them.
    int rounds = number == 1 ? 2 : 1;
    for (int round = 0; round < rounds; ++round) {
      std::vector<std::string> usable;
      for (const auto& n : world_names) {
        if (!excluded.count(n)) usable.push_back(n);
      }
      planner::Problem base = GroundInPerception(domain, prototypical, perceived, mapping, usable);
      ROAR_ASSIGN_OR_RETURN(attempt.planning, PlanWithSubstitution(domain, affordances, base,
                                                                   Without(scene, excluded), client,
                                                                   options.substitution));
      if (attempt.planning.has_plan) {
        // Alg. 1's problem (substitutes in, affordances added) in the perceived state.
        planner::Problem grounded =
            GroundInPerception(domain, attempt.planning.problem, perceived, mapping, usable);
        planner::ValidationResult v =
            planner::ValidatePlan(domain, grounded, attempt.planning.plan);
        if (v.valid) {
          attempt.plan = attempt.planning.plan;
          attempt.grounding = "valid in the perceived state";
          attempt.has_plan = true;
        } else {
          auto again = planner::Solve(domain, grounded, options.substitution.planner);
          if (again.ok() && again->status == planner::SearchStatus::kSolved) {
            attempt.plan = again->plan;
            attempt.grounding =
                absl::StrCat("re-planned from the perceived state (", v.message, ")");
            attempt.has_plan = true;
          } else {
            attempt.explanation = absl::StrCat(
                "no plan from the perceived state (the substitution's plan: ", v.message, ")");
          }
        }
        last_problem = grounded;
      } else {
        attempt.explanation = attempt.planning.explanation;
      }
      if (attempt.has_plan || round + 1 == rounds) break;
      bool more = false;
      for (const auto& d : CompareWithProblem(domain, prototypical, perceived, mapping)) {
        if (!d.in_problem || d.atom.args.empty()) continue;
        const std::string& object = d.atom.args[0];
        if (object == Lower(arm->manipulator()) || excluded.count(object)) continue;
        excluded[object] = absl::StrCat("displaced: ", d.message);
        more = true;
      }
      if (!more) break;
    }
    for (const auto& [object, why] : excluded) attempt.excluded.push_back({object, why});
    if (!attempt.has_plan) {
      std::string why = attempt.explanation;
      if (!attempt.excluded.empty()) {
        std::vector<std::string> parts;
        for (const auto& e : attempt.excluded)
          parts.push_back(absl::StrCat(e.object, " ", e.reason));
        why = absl::StrCat(why, " [left out: ", absl::StrJoin(parts, "; "), "]");
      }
      if (why.rfind("no plan", 0) != 0) why = absl::StrCat("no plan: ", why);
      result.account = number == 1 ? why : absl::StrCat("gave up at attempt ", number, ": ", why);
      attempt.recovery = "stop";
      if (options.on_plan) options.on_plan(attempt);
      result.attempts.push_back(std::move(attempt));
      break;
    }
    if (options.on_plan) options.on_plan(attempt);

    PlanExecutionOptions step_options = exec_options;
    step_options.run_id = run_id;
    step_options.attempt = number;
    step_options.on_start = nullptr;
    ROAR_ASSIGN_OR_RETURN(
        PlanExecutionResult executed,
        ExecutePlanOn(*arm, domain, affordances, attempt.plan, library, &client, step_options));
    // What the executed steps brought about that nobody perceives (stirred).
    last_done.clear();
    for (const auto& s : executed.steps) {
      if (s.report.status.ok()) last_done.push_back(s.step);
    }
    {
      planner::ValidationResult v = planner::ValidatePlan(domain, last_problem, last_done);
      std::set<planner::GroundAtom> before(last_problem.init.begin(), last_problem.init.end());
      for (const auto& atom : v.final_state) {
        const std::string& pred = domain.predicates[atom.predicate].name;
        if (mapping.Perceives(pred) || before.count(atom)) continue;
        NamedAtom named{pred, {}};
        for (int a : atom.args) named.args.push_back(last_problem.objects[a].name);
        achieved.insert(named);
      }
    }
    attempt.steps = std::move(executed.steps);
    attempt.failure = executed.failure;
    if (executed.completed) {
      result.executed = true;
      attempt.recovery = "done";
      if (options.on_attempt_end) options.on_attempt_end(attempt);
      result.attempts.push_back(std::move(attempt));
      break;
    }
    // Recovery.
    const StepFailure& f = attempt.failure;
    const StepOutcome& failed = attempt.steps.back();
    exec::Vec3 back = arm->HandPose().position;
    if (auto held = arm->Held()) {
      for (const auto& [name, grasp] : failed.start_grasp) {
        if (name == *held) back = grasp;
      }
    }
    switch (f.kind) {
      case FailureKind::kUnreachable:
        excluded[f.object] = absl::StrCat("unreachable: ", f.cause);
        attempt.recovery = absl::StrCat("plan again without the ", f.object,
                                        " (missing: ROAR's substitute takes its place)");
        break;
      case FailureKind::kLostGrasp:
        if (++lost_grasps[f.object] <= 1) {
          attempt.recovery = "retry: re-perceive and plan again from the current state";
        } else {
          excluded[f.object] = absl::StrCat("lost twice: ", f.cause);
          attempt.recovery =
              absl::StrCat("the ", f.object, " slipped twice: plan again without it (missing)");
        }
        break;
      case FailureKind::kUnexpectedState:
        attempt.recovery = "re-perceive and plan again from the current state";
        break;
      case FailureKind::kObjectFailed:
      case FailureKind::kToolFailed:
        excluded[f.object] = absl::StrCat("did not work: ", f.cause);
        attempt.recovery =
            absl::StrCat("put the ", f.object, " back; ask ROAR for the next substitute for the ",
                         f.object, " (Alg. 1 with it missing)");
        break;
      case FailureKind::kNone:
      case FailureKind::kOther:
        attempt.recovery = "stop: the failure is not one the loop recovers from";
        break;
    }
    if (arm->Held()) {
      absl::Status s = PutBack(*arm, back);
      if (!s.ok()) attempt.recovery += absl::StrCat(" (putting it back failed: ", s.message(), ")");
    }
    // What fell or was put down comes to rest before the world is perceived again.
    if (absl::Status s = arm->Wait(kSettleSeconds, nullptr, {}); !s.ok()) {
      attempt.recovery +=
          absl::StrCat(" (waiting for the world to settle failed: ", s.message(), ")");
    }
    bool stop = f.kind == FailureKind::kOther || f.kind == FailureKind::kNone;
    if (number == max_attempts || stop) {
      result.account =
          absl::StrCat("gave up after ", number, number == 1 ? " attempt" : " attempts", ": step ",
                       failed.index, " ", failed.step.ToString(), " failed (",
                       std::string(FailureKindName(f.kind)), ": ", f.cause, ")");
      if (!stop) attempt.recovery = "stop: no attempt left";
    }
    if (options.on_attempt_end) options.on_attempt_end(attempt);
    result.attempts.push_back(std::move(attempt));
    if (stop) break;
  }

  // The goal against the world: the last plan's problem after the steps that held, its
  // perceived predicates read from the world.
  result.final_state = Perceive(*arm, mapping);
  {
    planner::ValidationResult v = planner::ValidatePlan(domain, last_problem, last_done);
    planner::Problem after = last_problem;
    after.init = v.final_state;
    for (const auto& a : achieved)
      (void)planner::AddInitialAtom(domain, &after, a.predicate, a.args);
    planner::Problem measured =
        GroundInPerception(domain, after, result.final_state, mapping, world_names);
    result.false_goal = FalseGoalParts(domain, measured, measured.init);
    result.goal_holds = result.false_goal.empty();
    result.goal =
        planner::ConditionToString(domain, &measured, measured.goal, &measured.goal_variables);
  }
  int n = static_cast<int>(result.attempts.size());
  if (result.account.empty()) {
    result.account =
        result.goal_holds
            ? absl::StrCat("the goal holds after ", n, n == 1 ? " attempt" : " attempts")
            : absl::StrCat("every step held but the goal does not: ",
                           absl::StrJoin(result.false_goal, ", "), " false");
  } else if (!result.goal_holds && !result.false_goal.empty()) {
    result.account +=
        absl::StrCat("; false in the world: ", absl::StrJoin(result.false_goal, ", "));
  }
  result.world = exec::WorldState(*arm);
  result.simulated_seconds = arm->time() - sim_start;
  result.wall_seconds = Since(started);
  if (options.on_end) options.on_end(result, *arm);
  return result;
}

}  // namespace roar::robot
