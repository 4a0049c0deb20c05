// `roar-robot plan` (PDDL planning) and `roar-robot validate` (plan checking).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "command_util.h"
#include "roar/client/client.h"
#include "roar/common/args.h"
#include "roar/exec/scene.h"
#include "roar/planner/heuristic.h"
#include "roar/planner/parser.h"
#include "roar/planner/plan.h"
#include "roar/planner/planner.h"
#include "roar/planner/validator.h"
#include "roar/robot/substitution.h"

namespace roar::robot::cli {
namespace {

using namespace roar::planner;  // NOLINT: a .cc of one command

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

// Exit code for a failed load or plan call: missing files are "not found",
// everything else (bad PDDL, bad options) is an input error.
int ExitFor(const absl::Status& s) {
  return s.code() == absl::StatusCode::kNotFound &&
                 s.message().find("cannot open") != std::string::npos
             ? roar::cli::kExitNotFound
             : roar::cli::kExitUsage;
}

// Prints a failed load and returns its exit code.
int Fail(const std::string& program, const absl::Status& s) {
  return FailWith(program, s, ExitFor(s));
}

std::string Seconds(double s) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(4);
  o << s;
  return o.str();
}

std::string JsonSteps(const std::vector<PlanStep>& plan) {
  std::string o = "[";
  for (size_t i = 0; i < plan.size(); ++i) o += (i ? "," : "") + JsonString(plan[i].ToString());
  return o + "]";
}

std::string JsonStrings(const std::vector<std::string>& v) {
  std::string o = "[";
  for (size_t i = 0; i < v.size(); ++i) o += (i ? "," : "") + JsonString(v[i]);
  return o + "]";
}

std::string Fixed(double v, int decimals = 2) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(decimals);
  o << v;
  return o.str();
}

// `roar-robot plan ... --scene S`: plan with object substitution (Alg. 1)
// against the ROAR server.
int PlanWithScene(const std::string& domain_path, const std::string& problem_path,
                  const std::string& scene_path, const ServerFlags& server,
                  const SubstitutionOptions& options, const std::string& plan_out, bool json) {
  const std::string program = "roar-robot plan";
  auto task = LoadPlanningTask(domain_path, problem_path);
  if (!task.ok()) return Fail(program, task.status());
  auto scene = exec::LoadScene(scene_path);
  if (!scene.ok()) return FailWith(program, scene.status(), LoadExitCode(scene.status()));
  for (const auto& atom : AffordanceAtomsIn(task->domain, task->problem, task->affordances)) {
    std::cerr << program << ": warning: the problem lists the affordance atom " << atom
              << " (affordance facts come from ROAR)\n";
  }
  roar::Client client(server.Client());
  auto r =
      PlanWithSubstitution(task->domain, task->affordances, task->problem, *scene, client, options);
  if (!r.ok()) return FailWith(program, r.status(), ServerExitCode(r.status()));
  if (r->has_plan && !plan_out.empty()) {
    std::ofstream out(plan_out);
    out << FormatPlan(r->plan, static_cast<int64_t>(r->plan.size()), true);
    if (!out) {
      std::cerr << program << ": cannot write " << plan_out << "\n";
      return roar::cli::kExitFailure;
    }
  }
  if (json) {
    std::ostringstream o;
    o << "{\"status\":" << JsonString(r->has_plan ? "plan" : "no plan")
      << ",\"explanation\":" << JsonString(r->explanation)
      << ",\"prototypical_plan\":" << JsonSteps(r->prototypical_plan)
      << ",\"missing\":" << JsonStrings(r->missing)
      << ",\"unknown_scene_objects\":" << JsonStrings(r->unknown_scene_objects)
      << ",\"substitutions\":[";
    for (size_t i = 0; i < r->substitutions.size(); ++i) {
      const Substitution& sub = r->substitutions[i];
      o << (i ? "," : "") << "{\"missing\":" << JsonString(sub.missing)
        << ",\"required\":" << JsonStrings(sub.required)
        << ",\"used_by\":" << JsonStrings(sub.used_by) << ",\"unmet\":" << JsonStrings(sub.unmet)
        << ",\"chosen\":" << JsonString(sub.chosen) << ",\"candidates\":[";
      for (size_t k = 0; k < sub.candidates.size(); ++k) {
        const Candidate& c = sub.candidates[k];
        o << (k ? "," : "") << "{\"object\":" << JsonString(c.object) << ",\"rank\":" << c.rank
          << ",\"accepted\":" << (c.accepted ? "true" : "false")
          << ",\"verdict\":" << JsonString(c.verdict) << ",\"evidence\":[";
        for (size_t e = 0; e < c.evidence.size(); ++e) {
          const AffordanceEvidence& ev = c.evidence[e];
          o << (e ? "," : "") << "{\"predicate\":" << JsonString(ev.predicate)
            << ",\"score\":" << ev.score << ",\"confidence\":" << ev.confidence
            << ",\"provenance\":" << JsonString(ev.inferred ? "inferred" : "known")
            << ",\"model_version\":" << ev.model_version;
          if (!ev.lexical_sense.empty()) {
            o << ",\"lexical_sense\":" << JsonString(ev.lexical_sense)
              << ",\"inferred_from\":" << JsonStrings(ev.inferred_from);
          }
          o << "}";
        }
        o << "]}";
      }
      o << "]}";
    }
    o << "],\"plan\":" << JsonSteps(r->plan) << ",\"fetch_seconds\":" << r->fetch_seconds
      << ",\"plan_seconds\":" << r->plan_seconds
      << ",\"substitution_seconds\":" << r->substitution_seconds
      << ",\"total_seconds\":" << r->total_seconds << "}\n";
    std::cout << o.str();
  } else {
    std::cout << "prototypical plan (" << r->prototypical_plan.size() << " steps):\n";
    for (const auto& s : r->prototypical_plan) std::cout << "  " << s.ToString() << "\n";
    if (!r->unknown_scene_objects.empty()) {
      std::cout << "scene objects ROAR knows no affordance of: ";
      for (size_t i = 0; i < r->unknown_scene_objects.size(); ++i) {
        std::cout << (i ? ", " : "") << r->unknown_scene_objects[i];
      }
      std::cout << "\n";
    }
    if (r->missing.empty()) {
      std::cout << "missing from the scene: none\n";
    } else {
      std::cout << "missing from the scene: ";
      for (size_t i = 0; i < r->missing.size(); ++i) std::cout << (i ? ", " : "") << r->missing[i];
      std::cout << "\n";
    }
    for (const auto& sub : r->substitutions) {
      std::cout << "substitutes for " << sub.missing << " (needs";
      for (const auto& p : sub.required) std::cout << " " << p;
      std::cout << "; used by";
      for (const auto& u : sub.used_by) std::cout << " " << u;
      std::cout << "):\n";
      if (sub.candidates.empty()) std::cout << "  none in the scene\n";
      for (const auto& c : sub.candidates) {
        std::cout << "  " << c.object << "  rank " << Fixed(c.rank) << "  [";
        for (size_t e = 0; e < c.evidence.size(); ++e) {
          const auto& ev = c.evidence[e];
          std::cout << (e ? ", " : "") << ev.predicate << " " << Fixed(ev.score) << "/"
                    << Fixed(ev.confidence);
          if (!ev.lexical_sense.empty()) {
            // Never observed: inferred from the nearest known objects in the lexicon.
            std::cout << " inferred from ";
            for (size_t k = 0; k < ev.inferred_from.size(); ++k) {
              std::cout << (k ? ", " : "") << ev.inferred_from[k];
            }
            std::cout << " (lexicon: " << ev.lexical_sense << ")";
          } else {
            std::cout << (ev.inferred ? " inferred (model " + std::to_string(ev.model_version) + ")"
                                      : " known");
          }
        }
        std::cout << "]  " << (c.accepted ? "chosen: " : "") << c.verdict << "\n";
      }
    }
    if (r->has_plan) {
      std::cout << (r->missing.empty() ? "plan" : "updated plan") << " (" << r->plan.size()
                << " steps):\n";
      for (const auto& s : r->plan) std::cout << "  " << s.ToString() << "\n";
    } else {
      std::cout << r->explanation << "\n";
    }
    std::cout << "time: affordances " << Seconds(r->fetch_seconds) << " s, planning "
              << Seconds(r->plan_seconds) << " s, substitution " << Seconds(r->substitution_seconds)
              << " s, total " << Seconds(r->total_seconds) << " s\n";
  }
  return r->has_plan ? roar::cli::kExitOk : roar::cli::kExitFailure;
}

int RunPlan(std::span<const std::string> args) {
  std::string domain_path, problem_path, plan_out, search = "gbfs-ff", heuristic;
  std::string scene_path;
  ServerFlags server;
  SubstitutionOptions substitution;
  double time_limit = 0, memory_mb = 0, anytime = 10;
  int64_t max_expansions = -1;
  bool json = false, no_symmetry = false;
  std::string searches, heuristics;
  for (const auto& [name, summary] : RegisteredSearches())
    searches += "  " + name + ": " + summary + "\n";
  for (const auto& [name, summary] : RegisteredHeuristics())
    heuristics += "  " + name + ": " + summary + "\n";
  roar::cli::ArgParser p(
      "roar-robot plan", "--domain D --problem P [options]",
      "Plans with the built-in PDDL planner and writes the plan in the IPC format.\n"
      "With --scene, plans the way the paper's Alg. 1 does, against the ROAR server: the\n"
      "problem's and the scene's objects get their affordance facts from ROAR, the plan's\n"
      "objects missing from the scene are replaced by the scene objects ROAR ranks best\n"
      "among those holding every affordance the plan needs of them, and the updated plan\n"
      "is checked (or re-planned) before it is printed.\n"
      "Exit codes: 0 plan found, 1 no plan (unsolvable, a limit was hit, or no substitute),\n"
      "2 usage or PDDL error, 3 a file was not found, 4 the server could not be reached.");
  p.Option("domain", &domain_path, "D", "the PDDL domain file")
      .Option("problem", &problem_path, "P", "the PDDL problem file")
      .Option("plan-out", &plan_out, "FILE", "write the plan here (default: print it)")
      .Option("search", &search, "NAME", "the search algorithm (gbfs-ff, lama, astar, ...)")
      .Option("heuristic", &heuristic, "NAME", "the heuristic (default: the search's own)")
      .Option("time-limit", &time_limit, "S", "seconds for parse, ground and search (0: none)")
      .Option("anytime", &anytime, "S",
              "with --search lama: seconds to improve the first plan (default 10; it stops "
              "earlier when the plan is proven optimal, and at the time limit)")
      .Option("max-expansions", &max_expansions, "N", "expansion budget (-1: none)")
      .Option("memory-limit", &memory_mb, "MB", "search memory limit in MiB (0: none)")
      .Flag("no-symmetry", &no_symmetry,
            "store every state as it is (default: one state per set of states that differ only "
            "by swapping interchangeable objects, e.g. the balls of gripper)")
      .Flag("json", &json, "print the result as one JSON object")
      .Option("scene", &scene_path, "S", "the scene file (*.scene.json): plan with substitution")
      .Epilog("searches:\n" + searches + "heuristics:\n" + heuristics);
  AddServerOptions(p, &server, "with --scene: ");
  AddSubstitutionOptions(p, &substitution, "with --scene: ");
  if (auto code = p.ParseOrExit(args)) return *code;
  if (domain_path.empty() || problem_path.empty()) {
    std::cerr << "roar-robot plan: --domain and --problem are required\n";
    return roar::cli::kExitUsage;
  }
  if (time_limit < 0 || memory_mb < 0 || anytime < 0) {
    std::cerr << "roar-robot plan: limits must not be negative\n";
    return roar::cli::kExitUsage;
  }
  PlannerOptions options;
  options.search = search;
  options.heuristic = heuristic;
  options.anytime_seconds = anytime;
  options.symmetry = !no_symmetry;
  if (time_limit > 0) options.limits.time_seconds = time_limit;
  options.limits.max_expansions = max_expansions;
  if (memory_mb > 0) options.limits.max_memory_bytes = static_cast<int64_t>(memory_mb * 1048576.0);
  if (!scene_path.empty()) {
    if (auto code = CheckThresholds(substitution, "roar-robot plan")) return *code;
    substitution.planner = options;
    return PlanWithScene(domain_path, problem_path, scene_path, server, substitution, plan_out,
                         json);
  }
  auto result = SolveFiles(domain_path, problem_path, options);
  if (!result.ok()) return Fail("roar-robot plan", result.status());
  const PlannerResult& r = *result;
  bool solved = r.status == SearchStatus::kSolved;
  std::string plan_text = solved ? FormatPlan(r.plan, r.cost, r.unit_cost) : "";
  if (solved && !plan_out.empty()) {
    std::ofstream out(plan_out);
    out << plan_text;
    if (!out) {
      std::cerr << "roar-robot plan: cannot write " << plan_out << "\n";
      return roar::cli::kExitFailure;
    }
  }
  const SearchStatistics& s = r.search;
  if (json) {
    std::ostringstream o;
    o << "{\"status\":" << JsonString(std::string(SearchStatusName(r.status)))
      << ",\"search\":" << JsonString(search) << ",\"plan_length\":" << r.plan.size()
      << ",\"cost\":" << r.cost << ",\"unit_cost\":" << (r.unit_cost ? "true" : "false")
      << ",\"facts\":" << r.num_facts << ",\"operators\":" << r.num_operators
      << ",\"expanded\":" << s.expanded << ",\"generated\":" << s.generated
      << ",\"evaluated\":" << s.evaluated << ",\"stored_states\":" << s.stored_states
      << ",\"bytes_per_state\":" << s.bytes_per_state << ",\"initial_h\":" << s.initial_h
      << ",\"parse_seconds\":" << r.parse_seconds << ",\"ground_seconds\":" << r.ground_seconds
      << ",\"search_seconds\":" << r.search_seconds << ",\"total_seconds\":" << r.total_seconds
      << ",\"proved_optimal\":" << (s.proved_optimal ? "true" : "false")
      << ",\"symmetry_generators\":" << s.symmetry_generators
      << ",\"symmetric_objects\":" << s.symmetric_objects;
    if (s.first_cost >= 0) {
      o << ",\"first_cost\":" << s.first_cost << ",\"first_length\":" << s.first_length
        << ",\"first_seconds\":" << s.first_seconds << ",\"first_expanded\":" << s.first_expanded
        << ",\"improvements\":" << s.improvements
        << ",\"improvement_states\":" << s.improvement_states;
    }
    o << ",\"plan\":[";
    for (size_t i = 0; i < r.plan.size(); ++i)
      o << (i ? "," : "") << JsonString(r.plan[i].ToString());
    o << "]}\n";
    std::cout << o.str();
  } else {
    if (solved && plan_out.empty()) std::cout << plan_text;
    if (solved) {
      std::cout << "plan found: length " << r.plan.size() << ", cost " << r.cost
                << (r.unit_cost ? " (unit cost)" : " (general cost)") << "\n";
    } else {
      std::cout << "no plan: " << SearchStatusName(r.status) << "\n";
    }
    if (s.first_cost >= 0) {
      std::cout << "first plan: length " << s.first_length << ", cost " << s.first_cost << " after "
                << s.first_expanded << " expansions, " << Seconds(s.first_seconds) << " s; "
                << s.improvements << " cheaper plan" << (s.improvements == 1 ? "" : "s") << " since"
                << (s.proved_optimal ? "; proven optimal" : "") << "\n";
    }
    std::cout << "task: " << r.num_facts << " facts, " << r.num_operators << " operators\n"
              << "search: " << s.expanded << " expanded, " << s.generated << " generated, "
              << s.evaluated << " evaluated, " << s.stored_states << " states stored ("
              << std::llround(s.bytes_per_state) << " bytes each)\n"
              << "time: parse " << Seconds(r.parse_seconds) << " s, ground "
              << Seconds(r.ground_seconds) << " s, search " << Seconds(r.search_seconds)
              << " s, total " << Seconds(r.total_seconds) << " s\n";
  }
  return solved ? roar::cli::kExitOk : roar::cli::kExitFailure;
}

int RunValidate(std::span<const std::string> args) {
  std::string domain_path, problem_path, plan_path;
  roar::cli::ArgParser p(
      "roar-robot validate", "--domain D --problem P --plan FILE",
      "Checks a plan (IPC format) against a PDDL problem.\n"
      "Exit codes: 0 valid, 1 invalid, 2 usage or PDDL error, 3 file not found.");
  p.Option("domain", &domain_path, "D", "the PDDL domain file")
      .Option("problem", &problem_path, "P", "the PDDL problem file")
      .Option("plan", &plan_path, "FILE", "the plan file");
  if (auto code = p.ParseOrExit(args)) return *code;
  if (domain_path.empty() || problem_path.empty() || plan_path.empty()) {
    std::cerr << "roar-robot validate: --domain, --problem and --plan are required\n";
    return roar::cli::kExitUsage;
  }
  const std::string program = "roar-robot validate";
  auto domain = LoadDomain(domain_path);
  if (!domain.ok()) return Fail(program, domain.status());
  auto problem = LoadProblem(problem_path, *domain);
  if (!problem.ok()) return Fail(program, problem.status());
  auto plan = LoadPlan(plan_path);
  if (!plan.ok()) return Fail(program, plan.status());
  ValidationResult v = ValidatePlan(*domain, *problem, *plan);
  std::cout << v.message << "\n";
  return v.valid ? roar::cli::kExitOk : roar::cli::kExitFailure;
}

const roar::cli::CommandRegistrar kPlan("plan", "plan with the built-in PDDL planner", &RunPlan);
const roar::cli::CommandRegistrar kValidate("validate", "check a plan against a PDDL problem",
                                            &RunValidate);

}  // namespace
}  // namespace roar::robot::cli
