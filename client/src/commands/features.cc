// `roar features import FILE.csv | show OBJECT...`: object feature vectors.
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "cli_util.h"
#include "command_util.h"
#include "roar/common/command.h"

namespace roar::cli {
namespace {

namespace v1 = roar::v1;

int RunFeatures(Args args) {
  Global g;
  std::string verb;
  std::vector<std::string> rest;
  bool replace = false;
  ArgParser p("roar features", "import FILE.csv | show OBJECT...",
              "Object feature vectors. `import` reads a CSV whose header is\n"
              "object,FEATURE1,FEATURE2,... (one object per line, empty cells skipped);\n"
              "`show` prints the features of objects.");
  AddGlobal(p, g);
  p.Positional("VERB", &verb, "import or show")
      .Rest("ARGS", &rest, "file or objects")
      .Flag("replace", &replace, "import: remove features not in the file");
  if (auto rc = p.ParseOrExit(args, kProgram)) return *rc;
  auto client = MakeClient(g);
  if (verb == "show") {
    if (rest.empty()) return Usage(absl::InvalidArgumentError("features show: name an object"));
    v1::GetFeaturesRequest req;
    for (auto& o : rest) req.add_objects(o);
    auto r = client.GetFeatures(req);
    if (!r.ok()) return Fail(r.status());
    if (g.json) {
      std::cout << roar::cli::ToJson(*r) << "\n";
    } else {
      Table t({"object", "feature", "value"});
      for (const auto& o : r->objects()) {
        std::map<std::string, double> sorted(o.features().begin(), o.features().end());
        for (const auto& [f, v] : sorted) t.Add({o.object(), f, Fixed(v, 4)});
      }
      std::cout << t.Render();
      if (!r->unknown_objects().empty()) {
        std::cout << "unknown to ROAR: " << absl::StrJoin(r->unknown_objects(), ", ") << "\n";
      }
    }
    return r->unknown_objects().empty() ? roar::cli::kExitOk : roar::cli::kExitNotFound;
  }
  if (verb != "import" || rest.size() != 1) {
    return Usage(
        absl::InvalidArgumentError("usage: roar features import FILE.csv | show OBJECT..."));
  }
  const std::string& file = rest[0];
  auto records = roar::cli::ReadCsv(file, nullptr);
  if (!records.ok()) return Fail(records.status());
  if (records->size() < 2 || records->front().fields.size() < 2) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat(file, ": expected a header object,FEATURE,... and at least one row")));
  }
  const auto& header = records->front().fields;
  size_t objects = 0, values = 0;
  for (size_t r = 1; r < records->size(); ++r) {
    const auto& rec = (*records)[r];
    if (rec.fields.size() != header.size()) {
      return Fail(
          absl::InvalidArgumentError(absl::StrCat(file, ":", rec.line, ": ", rec.fields.size(),
                                                  " fields, the header has ", header.size())));
    }
    v1::SetFeaturesRequest req;
    req.set_object(rec.fields[0]);
    req.set_replace(replace);
    for (size_t c = 1; c < header.size(); ++c) {
      const std::string& cell = rec.fields[c];
      if (cell.empty()) continue;
      char* end = nullptr;
      double v = std::strtod(cell.c_str(), &end);
      if (end != cell.c_str() + cell.size() || !std::isfinite(v)) {
        return Fail(absl::InvalidArgumentError(
            absl::StrCat(file, ":", rec.line, ": ", header[c], " '", cell, "' is not a number")));
      }
      (*req.mutable_features())[header[c]] = v;
      ++values;
    }
    auto res = client.SetFeatures(req);
    if (!res.ok()) {
      return Fail(absl::Status(
          res.status().code(),
          absl::StrCat(file, ":", rec.line, ": ", std::string(res.status().message()))));
    }
    ++objects;
  }
  std::cout << "set " << values << " features of " << objects << " objects from " << file << "\n";
  return roar::cli::kExitOk;
}

const CommandRegistrar kFeatures("features", "object feature vectors", &RunFeatures,
                                 "import FILE.csv | show OBJECT...");

}  // namespace
}  // namespace roar::cli
