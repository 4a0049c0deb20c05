// The server, knowledge and planning task of a robot scenario's benchmarks.
#include "scenario_util.h"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "roar/common/status.h"
#include "roar/planner/parser.h"
#include "roar/robot/substitution.h"

namespace roar::bench {

absl::StatusOr<std::unique_ptr<server::Server>> StartServer(const std::string& dir) {
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  server::ServerOptions so;
  so.listen = "127.0.0.1:0";
  so.data_dir = dir;
  return server::Server::Start(so);
}

absl::Status ImportKnowledge(Client& client, const std::string& scenario) {
  std::ifstream in(scenario + "/knowledge.csv");
  std::string line;
  std::getline(in, line);
  v1::ObserveRequest req;
  req.set_request_id(NewRequestId());
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    size_t start = 0;
    for (size_t pos; (pos = line.find(',', start)) != std::string::npos; start = pos + 1) {
      f.push_back(line.substr(start, pos - start));
    }
    f.push_back(line.substr(start));
    if (f.size() < 6) continue;
    auto* o = req.add_observations();
    o->set_object(f[0]);
    o->set_action(f[1]);
    o->set_role(f[2]);
    o->set_predicate(f[3]);
    o->set_score(std::stod(f[4]));
    o->set_source(f[5] == "domain" ? v1::SOURCE_DOMAIN : v1::SOURCE_IMPORT);
  }
  if (auto r = client.Observe(req); !r.ok()) return r.status();
  while (!client.GetAffordances("spoon").ok()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return absl::OkStatus();
}

absl::StatusOr<ScenarioTask> LoadScenarioTask(const std::string& scenario) {
  ScenarioTask task;
  ROAR_ASSIGN_OR_RETURN(task.domain, roar::planner::LoadDomain(scenario + "/domain.pddl"));
  ROAR_ASSIGN_OR_RETURN(task.problem,
                        roar::planner::LoadProblem(scenario + "/problem.pddl", task.domain));
  ROAR_ASSIGN_OR_RETURN(task.affordances,
                        robot::DeclaredAffordances(scenario + "/domain.pddl", task.domain));
  return task;
}

}  // namespace roar::bench
