// libFuzzer target: the PDDL parser. The input is a domain, optionally
// followed by a problem after a line "%%"; both must parse or fail with a
// status, never crash, hang or leak.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "roar/planner/parser.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  size_t split = text.find("\n%%\n");
  std::string_view domain_text = text.substr(0, split);
  auto domain = roar::planner::ParseDomain(domain_text, "fuzz.pddl");
  if (domain.ok() && split != std::string_view::npos) {
    (void)roar::planner::ParseProblem(text.substr(split + 4), "fuzz-problem.pddl", *domain);
  }
  return 0;
}
