// Loaders of published data sets.
#include "roar/learners/datasets.h"

#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "csv.h"
#include "roar/common/status.h"

namespace roar::learners {
namespace {

absl::StatusOr<std::vector<internal::CsvRow>> ReadCsv(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::NotFoundError(absl::StrCat("cannot read ", path));
  std::stringstream s;
  s << f.rdbuf();
  ROAR_ASSIGN_OR_RETURN(auto rows, internal::ParseCsv(s.str(), path));
  if (rows.empty()) return absl::InvalidArgumentError(path + ": empty, expected a header");
  // Every record has as many fields as the header.
  for (const auto& row : rows) {
    if (row.fields.size() != rows[0].fields.size()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", row.line, ": expected ",
                                                     rows[0].fields.size(), " fields, got ",
                                                     row.fields.size()));
    }
  }
  return rows;
}

absl::StatusOr<int> Column(const internal::CsvRow& header, const std::string& name,
                           const std::string& path) {
  for (size_t i = 0; i < header.fields.size(); ++i) {
    if (header.fields[i] == name) return static_cast<int>(i);
  }
  return absl::InvalidArgumentError(absl::StrCat(path, ":1: expected a column '", name, "'"));
}

}  // namespace

absl::StatusOr<ForbesSituated> LoadForbesSituated(const std::string& dir) {
  ForbesSituated out;
  const std::string splits_path = dir + "/object_splits.csv";
  ROAR_ASSIGN_OR_RETURN(auto splits, ReadCsv(splits_path));
  ROAR_ASSIGN_OR_RETURN(int c_ds, Column(splits[0], "dataset", splits_path));
  ROAR_ASSIGN_OR_RETURN(int c_split, Column(splits[0], "split", splits_path));
  ROAR_ASSIGN_OR_RETURN(int c_obj, Column(splits[0], "objectUID", splits_path));
  std::map<std::string, bool> is_test;
  for (size_t i = 1; i < splits.size(); ++i) {
    const auto& f = splits[i].fields;
    if (f[static_cast<size_t>(c_ds)] != "situated") continue;
    const std::string& obj = f[static_cast<size_t>(c_obj)];
    is_test[obj] = f[static_cast<size_t>(c_split)] == "test";
    (is_test[obj] ? out.test_objects : out.train_objects).push_back(obj);
  }

  const std::string aff_path = dir + "/situated-affordances-sampled.csv";
  ROAR_ASSIGN_OR_RETURN(auto aff, ReadCsv(aff_path));
  ROAR_ASSIGN_OR_RETURN(int c_no, Column(aff[0], "affordancesNo", aff_path));
  ROAR_ASSIGN_OR_RETURN(int c_yes, Column(aff[0], "affordancesYes", aff_path));
  ROAR_ASSIGN_OR_RETURN(int c_aobj, Column(aff[0], "objectUID", aff_path));
  std::map<std::pair<std::string, std::string>, std::pair<int, int>> votes;  // (yes, no)
  for (size_t i = 1; i < aff.size(); ++i) {
    const auto& f = aff[i].fields;
    const std::string& obj = f[static_cast<size_t>(c_aobj)];
    if (!is_test.contains(obj)) continue;
    for (auto verb : absl::StrSplit(f[static_cast<size_t>(c_yes)], ',', absl::SkipEmpty())) {
      votes[{obj, std::string(verb)}].first++;
    }
    for (auto verb : absl::StrSplit(f[static_cast<size_t>(c_no)], ',', absl::SkipEmpty())) {
      votes[{obj, std::string(verb)}].second++;
    }
  }
  for (const auto& [key, v] : votes) {
    const auto& [obj, verb] = key;
    const auto [yes, no] = v;
    if (is_test.at(obj)) {
      if (yes == no) {
        ++out.ties;
        continue;
      }
      out.test.push_back(NamedCell{obj, verb, "null", yes > no ? 1.0 : 0.0, 1.0});
    } else {
      out.train.push_back(NamedCell{obj, verb, "null", static_cast<double>(yes) / (yes + no),
                                    static_cast<double>(yes + no)});
    }
  }

  const std::string prop_path = dir + "/situated-properties.csv";
  ROAR_ASSIGN_OR_RETURN(auto props, ReadCsv(prop_path));
  ROAR_ASSIGN_OR_RETURN(int c_pobj, Column(props[0], "objectUID", prop_path));
  const std::set<std::string> skip = {"cocoImgID", "cocoAnnID", "objectUID"};
  std::map<std::string, std::pair<std::vector<double>, int>> sums;
  const size_t width = props[0].fields.size();
  for (size_t i = 1; i < props.size(); ++i) {
    const auto& f = props[i].fields;
    auto& [sum, n] = sums[f[static_cast<size_t>(c_pobj)]];
    sum.resize(width, 0.0);
    for (size_t c = 0; c < width; ++c) {
      if (skip.contains(props[0].fields[c])) continue;
      if (f[c] != "0" && f[c] != "1") {
        return absl::InvalidArgumentError(absl::StrCat(prop_path, ":", props[i].line, ":", c + 1,
                                                       ": expected 0 or 1, got '", f[c], "'"));
      }
      sum[c] += f[c] == "1";
    }
    ++n;
  }
  for (const auto& [obj, s] : sums) {
    if (!is_test.contains(obj)) continue;
    for (size_t c = 0; c < width; ++c) {
      if (skip.contains(props[0].fields[c])) continue;
      out.features.push_back(NamedFeature{obj, props[0].fields[c], s.first[c] / s.second});
    }
  }
  return out;
}

}  // namespace roar::learners
