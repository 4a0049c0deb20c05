// --push OBJECT:FX,FY,FZ@START+DURATION of `roar-robot exec` and `roar-robot run`: a force
// pushed on an object during the simulation (fault injection).
#pragma once

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_split.h"
#include "roar/exec/arm.h"

namespace roar::robot::cli {

// Parses OBJECT:FX,FY,FZ@START+DURATION.
inline absl::StatusOr<exec::Disturbance> ParsePush(const std::string& text) {
  exec::Disturbance d;
  auto bad = absl::InvalidArgumentError("--push '" + text +
                                        "': expected OBJECT:FX,FY,FZ@START+DURATION (N, s)");
  size_t colon = text.find(':'), at = text.find('@'), plus = text.find('+', at);
  if (colon == std::string::npos || at == std::string::npos || plus == std::string::npos ||
      colon > at) {
    return bad;
  }
  d.object = text.substr(0, colon);
  std::vector<std::string> f = absl::StrSplit(text.substr(colon + 1, at - colon - 1), ',');
  if (f.size() != 3) return bad;
  for (int k = 0; k < 3; ++k) {
    if (!absl::SimpleAtod(f[k], &d.force[k])) return bad;
  }
  if (!absl::SimpleAtod(text.substr(at + 1, plus - at - 1), &d.start) ||
      !absl::SimpleAtod(text.substr(plus + 1), &d.duration)) {
    return bad;
  }
  return d;
}

}  // namespace roar::robot::cli
