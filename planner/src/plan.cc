// Plan steps and the IPC plan format.
#include "roar/planner/plan.h"

#include <cctype>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "roar/common/status.h"

namespace roar::planner {

std::string PlanStep::ToString() const {
  std::string s = "(" + action;
  for (const std::string& a : args) s += " " + a;
  return s + ")";
}

std::vector<PlanStep> PlanFromOperators(const Task& task, const std::vector<int>& ops) {
  std::vector<PlanStep> plan;
  for (int op : ops) {
    if (task.IsArtificial(op)) continue;
    const GroundOperator& o = task.operators[op];
    PlanStep step{task.domain->actions[o.action].name, {}};
    for (int x : o.args) step.args.push_back(task.problem->objects[x].name);
    plan.push_back(std::move(step));
  }
  return plan;
}

std::string FormatPlan(const std::vector<PlanStep>& plan, int64_t cost, bool unit_cost) {
  std::string out;
  for (const PlanStep& s : plan) out += s.ToString() + "\n";
  out += absl::StrCat("; cost = ", cost, unit_cost ? " (unit cost)" : " (general cost)", "\n");
  return out;
}

absl::StatusOr<std::vector<PlanStep>> ParsePlan(std::string_view text, const std::string& file) {
  std::vector<PlanStep> plan;
  int line = 1;
  size_t pos = 0;
  auto err = [&](size_t at, size_t line_start, const std::string& what) {
    return absl::InvalidArgumentError(
        absl::StrCat(file, ":", line, ":", at - line_start + 1, ": ", what));
  };
  while (pos <= text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view l = text.substr(pos, end - pos);
    size_t cut = l.find(';');
    if (cut != std::string_view::npos) l = l.substr(0, cut);
    size_t i = 0;
    auto skip = [&] {
      while (i < l.size() && std::isspace(static_cast<unsigned char>(l[i]))) ++i;
    };
    skip();
    if (i < l.size()) {
      // Optional "time:" prefix.
      size_t colon = l.find(':');
      size_t open = l.find('(');
      if (colon != std::string_view::npos && open != std::string_view::npos && colon < open) {
        i = colon + 1;
        skip();
      }
      if (i >= l.size() || l[i] != '(') return err(pos + i, pos, "expected '(' starting a step");
      size_t close = l.find(')', i);
      if (close == std::string_view::npos)
        return err(pos + l.size(), pos, "expected ')' closing the step");
      std::vector<std::string> words;
      std::string word;
      for (size_t k = i + 1; k < close; ++k) {
        char c = l[k];
        if (c == '(') return err(pos + k, pos, "expected a name, found '('");
        if (std::isspace(static_cast<unsigned char>(c))) {
          if (!word.empty()) words.push_back(std::move(word));
          word.clear();
        } else {
          word += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        }
      }
      if (!word.empty()) words.push_back(std::move(word));
      if (words.empty()) return err(pos + i + 1, pos, "expected an action name, found ')'");
      PlanStep step{words[0], std::vector<std::string>(words.begin() + 1, words.end())};
      plan.push_back(std::move(step));
      // Anything after ')' may only be a duration "[d]".
      i = close + 1;
      skip();
      if (i < l.size() && l[i] != '[') return err(pos + i, pos, "expected the end of the line");
    }
    if (end == text.size()) break;
    pos = end + 1;
    ++line;
  }
  return plan;
}

absl::StatusOr<std::vector<PlanStep>> LoadPlan(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open the file"));
  std::ostringstream s;
  s << in.rdbuf();
  return ParsePlan(s.str(), path);
}

}  // namespace roar::planner
