// Planner benchmark: parse, ground and search times, task sizes, expansions,
// plan length and bytes per stored state on generated problems of growing
// size, for GBFS+FF and A* (h_max), with blind A* as the baseline that shows
// what the heuristics buy. Prints a Markdown table.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "pddl_generators.h"
#include "roar/common/args.h"
#include "roar/planner/parser.h"
#include "roar/planner/planner.h"
#include "roar/planner/validator.h"

namespace {

using namespace roar::planner;  // NOLINT: a benchmark program

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Case {
  std::string family, size, domain_file, problem;
};

// CPU seconds of this process: unlike wall time, barely affected by other
// programs sharing the machine.
double CpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

void Run(const Case& c, const std::string& search, const std::string& heuristic, double limit) {
  double cpu_start = CpuSeconds();
  TerminationCondition clock;
  auto domain = ParseDomain(ReadFile(c.domain_file), c.domain_file);
  auto problem = domain.ok() ? ParseProblem(c.problem, c.family + ".pddl", *domain)
                             : absl::StatusOr<Problem>(domain.status());
  double parse = clock.ElapsedSeconds();
  if (!problem.ok()) {
    std::cerr << problem.status() << "\n";
    return;
  }
  PlannerOptions options;
  options.search = search;
  options.heuristic = heuristic;
  options.limits.time_seconds = limit;
  auto r = Solve(*domain, *problem, options);
  if (!r.ok()) {
    std::cerr << r.status() << "\n";
    return;
  }
  bool solved = r->status == SearchStatus::kSolved;
  std::string valid = "-";
  if (solved) valid = ValidatePlan(*domain, *problem, r->plan).valid ? "yes" : "NO";
  double total = parse + r->total_seconds;
  double cpu = CpuSeconds() - cpu_start;
  int64_t bound = (r->num_facts + 7) / 8 + 16;
  std::printf(
      "| %s | %s | %s%s | %.4f | %.4f | %.4f | %.4f | %.4f | %d | %d | %lld | %s | %s | %.1f / %.1f / "
      "%lld |\n",
      c.family.c_str(), c.size.c_str(), search.c_str(),
      heuristic.empty() ? "" : ("(" + heuristic + ")").c_str(), parse, r->ground_seconds,
      r->search_seconds, total, cpu, r->num_facts, r->num_operators,
      static_cast<long long>(r->search.expanded),
      solved ? std::to_string(r->plan.size()).c_str()
             : std::string(SearchStatusName(r->status)).c_str(),
      valid.c_str(), r->search.bytes_per_state, r->search.allocated_bytes_per_state,
      static_cast<long long>(bound));
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  using roar::planner::testing::BlocksworldProblem;
  using roar::planner::testing::GripperProblem;
  using roar::planner::testing::LogisticsProblem;
  std::string data = ROAR_PDDL_DATA_DIR;
  double limit = 60;
  bool quick = false;
  roar::cli::ArgParser p("roar-planner-bench", "[--quick] [--time-limit S] [--data DIR]",
                         "Benchmarks the PDDL planner on generated problems.");
  p.Option("time-limit", &limit, "S", "seconds per run")
      .Option("data", &data, "DIR", "directory of the domain files")
      .Flag("quick", &quick, "small sizes only");
  if (auto exit_code = p.ParseMain(argc, argv)) return *exit_code;
  std::vector<int> blocks =
      quick ? std::vector<int>{6, 12} : std::vector<int>{6, 9, 12, 20, 30, 40};
  std::vector<int> balls = quick ? std::vector<int>{4, 8} : std::vector<int>{4, 8, 20, 50, 100};
  std::vector<int> packages = quick ? std::vector<int>{3, 6} : std::vector<int>{3, 6, 12, 24, 40};
  std::vector<Case> cases;
  for (int n : blocks) {
    cases.push_back({"blocksworld", std::to_string(n), data + "/blocksworld-domain.pddl",
                     BlocksworldProblem(n, 1)});
  }
  for (int n : balls) {
    cases.push_back(
        {"gripper", std::to_string(n), data + "/gripper-domain.pddl", GripperProblem(n)});
  }
  for (int n : packages) {
    int cities = std::max(2, n / 3);
    cases.push_back({"logistics", std::to_string(n), data + "/logistics-domain.pddl",
                     LogisticsProblem(cities, 3, std::max(1, cities / 3), n, 1)});
  }
  std::printf(
      "| domain | size | search | parse s | ground s | search s | total s | total cpu s | facts | "
      "ground actions | expanded | plan length | valid | bytes/state: used / allocated / ⌈F/8⌉+16 "
      "|\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Case& c : cases) {
    Run(c, "gbfs-ff", "", limit);
    Run(c, "astar", "", limit);
    Run(c, "astar", "blind", limit);
  }
  return 0;
}
