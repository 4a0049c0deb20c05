#include "priority.h"

#include <sched.h>
#include <sys/resource.h>

#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"

namespace roar::server {

absl::Status LowerPriority(pid_t task, int nice, const std::vector<int>& cpus) {
  // The niceness first: SCHED_IDLE ignores it, but it is what stays if a
  // policy change does not take.
  if (setpriority(PRIO_PROCESS, static_cast<id_t>(task), nice) != 0) {
    return absl::PermissionDeniedError(
        absl::StrCat("setpriority(", task, ", ", nice, "): ", std::strerror(errno)));
  }
  sched_param param{};
  param.sched_priority = 0;
  if (sched_setscheduler(task, SCHED_IDLE, &param) != 0) {
    return absl::PermissionDeniedError(
        absl::StrCat("sched_setscheduler(", task, ", SCHED_IDLE): ", std::strerror(errno)));
  }
  if (!cpus.empty()) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (int c : cpus) CPU_SET(c, &set);
    if (sched_setaffinity(task, sizeof set, &set) != 0) {
      return absl::PermissionDeniedError(
          absl::StrCat("sched_setaffinity(", task, "): ", std::strerror(errno)));
    }
  }
  return absl::OkStatus();
}

}  // namespace roar::server
