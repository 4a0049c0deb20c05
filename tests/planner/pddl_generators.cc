// Random but reproducible PDDL problems for tests and benchmarks.
#include "pddl_generators.h"

#include <algorithm>
#include <random>
#include <vector>

namespace roar::planner::testing {
namespace {

// Splits a random permutation of the blocks into random towers, bottom first.
std::vector<std::vector<int>> RandomTowers(int n, std::mt19937& rng) {
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::vector<int>> towers;
  std::uniform_int_distribution<int> coin(0, 2);
  for (int b : order) {
    if (towers.empty() || coin(rng) == 0) towers.emplace_back();
    towers.back().push_back(b);
  }
  return towers;
}

std::string Block(int i) { return "b" + std::to_string(i + 1); }

}  // namespace

std::string BlocksworldProblem(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  auto start = RandomTowers(n, rng);
  auto goal = RandomTowers(n, rng);
  std::string s = "(define (problem blocks-" + std::to_string(n) + "-" + std::to_string(seed) +
                  ")\n  (:domain blocksworld)\n  (:objects";
  for (int i = 0; i < n; ++i) s += " " + Block(i);
  s += ")\n  (:init (arm-empty)";
  for (const auto& t : start) {
    s += " (on-table " + Block(t[0]) + ")";
    for (size_t k = 1; k < t.size(); ++k) s += " (on " + Block(t[k]) + " " + Block(t[k - 1]) + ")";
    s += " (clear " + Block(t.back()) + ")";
  }
  s += ")\n  (:goal (and";
  for (const auto& t : goal) {
    s += " (on-table " + Block(t[0]) + ")";
    for (size_t k = 1; k < t.size(); ++k) s += " (on " + Block(t[k]) + " " + Block(t[k - 1]) + ")";
  }
  return s + ")))\n";
}

std::string GripperProblem(int balls) {
  std::string s = "(define (problem gripper-" + std::to_string(balls) +
                  ")\n  (:domain gripper-strips)\n  (:objects rooma roomb left right";
  for (int i = 1; i <= balls; ++i) s += " ball" + std::to_string(i);
  s += ")\n  (:init (room rooma) (room roomb) (gripper left) (gripper right) (at-robby rooma)"
       " (free left) (free right)";
  for (int i = 1; i <= balls; ++i) {
    s += " (ball ball" + std::to_string(i) + ") (at ball" + std::to_string(i) + " rooma)";
  }
  s += ")\n  (:goal (and";
  for (int i = 1; i <= balls; ++i) s += " (at ball" + std::to_string(i) + " roomb)";
  return s + ")))\n";
}

std::string LogisticsProblem(int cities, int locations, int airplanes, int packages,
                             uint32_t seed) {
  std::mt19937 rng(seed);
  auto place = [](int c, int l) {
    return (l == 0 ? "apt" : "loc") + std::to_string(c + 1) + "-" + std::to_string(l);
  };
  std::string s = "(define (problem logistics-" + std::to_string(cities) + "-" +
                  std::to_string(packages) + ")\n  (:domain logistics)\n  (:objects";
  for (int c = 0; c < cities; ++c) s += " city" + std::to_string(c + 1);
  s += " - city";
  for (int c = 0; c < cities; ++c) s += " " + place(c, 0);
  s += " - airport";
  if (locations > 1) {
    for (int c = 0; c < cities; ++c) {
      for (int l = 1; l < locations; ++l) s += " " + place(c, l);
    }
    s += " - location";
  }
  for (int c = 0; c < cities; ++c) s += " truck" + std::to_string(c + 1);
  s += " - truck";
  for (int a = 0; a < airplanes; ++a) s += " plane" + std::to_string(a + 1);
  s += " - airplane";
  for (int p = 0; p < packages; ++p) s += " pkg" + std::to_string(p + 1);
  s += " - package)\n  (:init";
  std::uniform_int_distribution<int> city(0, cities - 1), loc(0, locations - 1);
  for (int c = 0; c < cities; ++c) {
    for (int l = 0; l < locations; ++l)
      s += " (in-city " + place(c, l) + " city" + std::to_string(c + 1) + ")";
    s += " (at truck" + std::to_string(c + 1) + " " + place(c, loc(rng)) + ")";
  }
  for (int a = 0; a < airplanes; ++a)
    s += " (at plane" + std::to_string(a + 1) + " " + place(city(rng), 0) + ")";
  std::vector<std::string> goals;
  for (int p = 0; p < packages; ++p) {
    s += " (at pkg" + std::to_string(p + 1) + " " + place(city(rng), loc(rng)) + ")";
    goals.push_back(" (at pkg" + std::to_string(p + 1) + " " + place(city(rng), loc(rng)) + ")");
  }
  s += ")\n  (:goal (and";
  for (const auto& g : goals) s += g;
  return s + ")))\n";
}

std::string ChildsnackProblem(int children, int trays, uint32_t seed) {
  std::mt19937 rng(seed);
  const int sandwiches = (children * 13 + 9) / 10;
  const int allergic = children * 4 / 10;
  auto name = [](const char* kind, int i) { return kind + std::to_string(i + 1); };
  auto list = [&](const char* kind, int n, const char* type) {
    std::string out = "\n   ";
    for (int i = 0; i < n; ++i) out += " " + name(kind, i);
    return out + " - " + type;
  };
  // Which portions are gluten-free and which children are allergic.
  auto pick = [&](int n, int k) {
    std::vector<int> order(n);
    for (int i = 0; i < n; ++i) order[i] = i;
    std::shuffle(order.begin(), order.end(), rng);
    order.resize(k);
    return order;
  };
  std::string s = "(define (problem childsnack-" + std::to_string(children) + "-" +
                  std::to_string(seed) + ")\n  (:domain child-snack)\n  (:objects" +
                  list("child", children, "child") + list("bread", children, "bread-portion") +
                  list("content", children, "content-portion") + list("tray", trays, "tray") +
                  list("table", 3, "place") + list("sandw", sandwiches, "sandwich") + ")\n  (:init";
  for (int t = 0; t < trays; ++t) s += " (at " + name("tray", t) + " kitchen)";
  for (int i = 0; i < children; ++i) {
    s += " (at_kitchen_bread " + name("bread", i) + ") (at_kitchen_content " + name("content", i) +
         ")";
  }
  for (int b : pick(children, allergic)) s += " (no_gluten_bread " + name("bread", b) + ")";
  for (int c : pick(children, allergic)) s += " (no_gluten_content " + name("content", c) + ")";
  std::vector<bool> is_allergic(children, false);
  for (int c : pick(children, allergic)) is_allergic[c] = true;
  std::uniform_int_distribution<int> table(0, 2);
  for (int c = 0; c < children; ++c) {
    s += std::string(is_allergic[c] ? " (allergic_gluten " : " (not_allergic_gluten ") +
         name("child", c) + ") (waiting " + name("child", c) + " " + name("table", table(rng)) +
         ")";
  }
  for (int i = 0; i < sandwiches; ++i) s += " (notexist " + name("sandw", i) + ")";
  s += ")\n  (:goal (and";
  for (int c = 0; c < children; ++c) s += " (served " + name("child", c) + ")";
  return s + ")))\n";
}

}  // namespace roar::planner::testing
