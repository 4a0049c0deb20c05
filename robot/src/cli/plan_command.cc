// `roar-robot plan` (PDDL planning) and `roar-robot validate` (plan checking).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "command.h"
#include "roar/common/args.h"
#include "roar/robot/pddl/heuristic.h"
#include "roar/robot/pddl/parser.h"
#include "roar/robot/pddl/plan.h"
#include "roar/robot/pddl/planner.h"
#include "roar/robot/pddl/validator.h"

namespace roar::robot::cli {
namespace {

using namespace roar::robot::pddl;  // NOLINT: a .cc of one command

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

// Parses the arguments; returns an exit code when the command should end
// now (usage error, or --help printed).
std::optional<int> ParseOrExit(roar::cli::ArgParser& p, std::span<const std::string> args,
                               const std::string& program) {
  auto parsed = p.Parse(args);
  if (!parsed.ok()) {
    std::cerr << program << ": " << parsed.status().message() << "\n";
    return roar::cli::kExitUsage;
  }
  if (parsed->help) {
    std::cout << p.Help();
    return roar::cli::kExitOk;
  }
  return std::nullopt;
}

// Prints a failed load and returns its exit code.
int Fail(const std::string& program, const absl::Status& s) {
  std::cerr << program << ": " << s.message() << "\n";
  return ExitFor(s);
}

std::string Seconds(double s) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(4);
  o << s;
  return o.str();
}

int RunPlan(std::span<const std::string> args) {
  std::string domain_path, problem_path, plan_out, search = "gbfs-ff", heuristic;
  double time_limit = 0, memory_mb = 0;
  int64_t max_expansions = -1;
  bool json = false;
  std::string searches, heuristics;
  for (const auto& [name, summary] : RegisteredSearches())
    searches += "  " + name + ": " + summary + "\n";
  for (const auto& [name, summary] : RegisteredHeuristics())
    heuristics += "  " + name + ": " + summary + "\n";
  roar::cli::ArgParser p(
      "roar-robot plan", "--domain D --problem P [options]",
      "Plans with the built-in PDDL planner and writes the plan in the IPC format.\n"
      "Exit codes: 0 plan found, 1 no plan (unsolvable or a limit was hit), 2 usage or\n"
      "PDDL error, 3 a file was not found.");
  p.Option("domain", &domain_path, "D", "the PDDL domain file")
      .Option("problem", &problem_path, "P", "the PDDL problem file")
      .Option("plan-out", &plan_out, "FILE", "write the plan here (default: print it)")
      .Option("search", &search, "NAME", "the search algorithm (gbfs-ff, astar, ...)")
      .Option("heuristic", &heuristic, "NAME", "the heuristic (default: the search's own)")
      .Option("time-limit", &time_limit, "S", "seconds for parse, ground and search (0: none)")
      .Option("max-expansions", &max_expansions, "N", "expansion budget (-1: none)")
      .Option("memory-limit", &memory_mb, "MB", "search memory limit in MiB (0: none)")
      .Flag("json", &json, "print the result as one JSON object")
      .Epilog("searches:\n" + searches + "heuristics:\n" + heuristics);
  if (auto code = ParseOrExit(p, args, "roar-robot plan")) return *code;
  if (domain_path.empty() || problem_path.empty()) {
    std::cerr << "roar-robot plan: --domain and --problem are required\n";
    return roar::cli::kExitUsage;
  }
  if (time_limit < 0 || memory_mb < 0) {
    std::cerr << "roar-robot plan: limits must not be negative\n";
    return roar::cli::kExitUsage;
  }
  PlannerOptions options;
  options.search = search;
  options.heuristic = heuristic;
  if (time_limit > 0) options.limits.time_seconds = time_limit;
  options.limits.max_expansions = max_expansions;
  if (memory_mb > 0) options.limits.max_memory_bytes = static_cast<int64_t>(memory_mb * 1048576.0);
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
      << ",\"plan\":[";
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
  if (auto code = ParseOrExit(p, args, "roar-robot validate")) return *code;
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

const CommandRegistrar kPlan({"plan", "plan with the built-in PDDL planner", &RunPlan});
const CommandRegistrar kValidate({"validate", "check a plan against a PDDL problem", &RunValidate});

}  // namespace
}  // namespace roar::robot::cli
