// The learner registry, the model's shared behaviour (calibrated
// predictions, top missing cells) and the model file format.
#include "roar/learners/learner.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "fit_support.h"
#include "roar/common/registry.h"
#include "roar/common/status.h"

namespace roar::learners {
namespace {

// Version 2 adds the calibrated range and the evidence per object and column;
// version 1 files still load (no range, no evidence bound).
constexpr std::string_view kMagic = "ROARMDL2";
constexpr std::string_view kMagicV1 = "ROARMDL1";

common::Registry<LearnerFactory>& Learners() {
  static auto* registry = new common::Registry<LearnerFactory>("learner");
  return *registry;
}

void WriteNames(internal::ByteWriter& w, const std::vector<std::string>& names) {
  w.Pod<uint64_t>(names.size());
  for (const auto& n : names) w.Str(n);
}
std::vector<std::string> ReadNames(internal::ByteReader& r) {
  const auto n = r.Pod<uint64_t>();
  std::vector<std::string> names;
  for (uint64_t i = 0; i < n && r.ok(); ++i) names.push_back(r.Str());
  return names;
}

}  // namespace

bool RegisterLearner(const std::string& name, LearnerFactory factory) {
  common::Registrar<LearnerFactory>(Learners(), name, "", std::move(factory));
  return true;
}

absl::StatusOr<std::unique_ptr<Learner>> MakeLearner(std::string_view name) {
  ROAR_ASSIGN_OR_RETURN(const auto* entry, Learners().Find(name));
  return entry->value();
}

std::vector<std::string> LearnerNames() { return Learners().Names(); }

double Model::EvidenceBound(const CellKey& key) const {
  const auto& ow = common_.object_evidence;
  const auto& cw = common_.column_evidence;
  if (ow.empty() || cw.empty()) return 1.0;  // a version-1 model file
  const auto o = static_cast<size_t>(key.object);
  const auto c = static_cast<size_t>(key.action) * vocabulary().roles.size() +
                 static_cast<size_t>(key.role);
  const double w = std::min(o < ow.size() ? ow[o] : 0.0, c < cw.size() ? cw[c] : 0.0);
  return 1.0 - std::pow(2.0, -w);
}

Prediction Model::Calibrate(const CellKey& key, double decision) const {
  const double d = std::clamp(decision, common_.calib_low, common_.calib_high);
  const double z = common_.calib_scale * internal::KnotLogit(common_, d) + common_.calib_offset;
  const double score = 1.0 / (1.0 + std::exp(-std::clamp(z, -50.0, 50.0)));
  return Prediction{score, std::abs(2.0 * score - 1.0) * EvidenceBound(key)};
}

void Model::Predict(std::span<const CellKey> cells, std::span<Prediction> out) const {
  std::vector<double> d(cells.size());
  Decide(cells, d);
  for (size_t i = 0; i < cells.size(); ++i) out[i] = Calibrate(cells[i], d[i]);
}

absl::StatusOr<Prediction> Model::Predict(std::string_view object, std::string_view action,
                                          std::string_view role) const {
  const Vocabulary& v = vocabulary();
  auto find = [](const std::vector<std::string>& names, std::string_view n) -> int32_t {
    auto it = std::find(names.begin(), names.end(), n);
    return it == names.end() ? -1 : static_cast<int32_t>(it - names.begin());
  };
  CellKey key{find(v.objects, object), find(v.actions, action), find(v.roles, role)};
  if (key.object < 0)
    return absl::NotFoundError(absl::StrCat("unknown object '", std::string(object), "'"));
  if (key.action < 0)
    return absl::NotFoundError(absl::StrCat("unknown action '", std::string(action), "'"));
  if (key.role < 0)
    return absl::NotFoundError(absl::StrCat("unknown role '", std::string(role), "'"));
  Prediction p;
  Predict(std::span<const CellKey>(&key, 1), std::span<Prediction>(&p, 1));
  return p;
}

bool Model::IsKnown(const CellKey& key) const {
  return std::binary_search(common_.known.begin(), common_.known.end(), PackKey(key));
}

absl::StatusOr<std::vector<ScoredCell>> Model::TopMissing(std::string_view object, size_t limit,
                                                          double min_confidence) const {
  const Vocabulary& v = vocabulary();
  auto it = std::find(v.objects.begin(), v.objects.end(), object);
  if (it == v.objects.end()) {
    return absl::NotFoundError(absl::StrCat("unknown object '", std::string(object), "'"));
  }
  const auto o = static_cast<int32_t>(it - v.objects.begin());
  std::vector<CellKey> cells;
  for (int32_t a = 0; a < static_cast<int32_t>(v.actions.size()); ++a) {
    for (int32_t r = 0; r < static_cast<int32_t>(v.roles.size()); ++r) {
      CellKey k{o, a, r};
      if (!IsKnown(k)) cells.push_back(k);
    }
  }
  std::vector<Prediction> preds(cells.size());
  Predict(cells, preds);
  std::vector<size_t> order;
  for (size_t i = 0; i < cells.size(); ++i) {
    if (preds[i].score >= 0.5 && preds[i].confidence >= min_confidence) order.push_back(i);
  }
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return preds[a].score > preds[b].score; });
  if (order.size() > limit) order.resize(limit);
  std::vector<ScoredCell> out;
  for (size_t i : order) {
    const CellKey& k = cells[i];
    out.push_back(ScoredCell{v.objects[static_cast<size_t>(k.object)],
                             v.actions[static_cast<size_t>(k.action)],
                             v.roles[static_cast<size_t>(k.role)], preds[i]});
  }
  return out;
}

std::string Model::Serialize() const {
  std::string out(kMagic);
  internal::ByteWriter w(&out);
  w.Str(learner());
  const Params p = params();
  w.Pod<uint64_t>(p.size());
  for (const auto& [k, val] : p) {
    w.Str(k);
    w.Str(val);
  }
  const Vocabulary& v = vocabulary();
  w.Pod<int32_t>(static_cast<int32_t>(v.kind));
  WriteNames(w, v.objects);
  WriteNames(w, v.actions);
  WriteNames(w, v.roles);
  w.Pod<uint64_t>(common_.known.size());
  out.append(reinterpret_cast<const char*>(common_.known.data()),
             common_.known.size() * sizeof(uint64_t));
  w.Pod(common_.calib_scale);
  w.Pod(common_.calib_offset);
  w.Pod(common_.calib_low);
  w.Pod(common_.calib_high);
  w.Doubles(common_.knot_decisions);
  w.Doubles(common_.knot_logits);
  w.Doubles(common_.object_evidence);
  w.Doubles(common_.column_evidence);
  std::string payload;
  SerializePayload(&payload);
  w.Str(payload);
  return out;
}

absl::Status Model::Save(const std::string& path) const {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) return absl::PermissionDeniedError(absl::StrCat("cannot write model file ", path));
  const std::string bytes = Serialize();
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  f.close();
  if (!f) return absl::DataLossError(absl::StrCat("writing model file ", path, " failed"));
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<Model>> LoadModel(std::string_view bytes) {
  const bool v1 = bytes.substr(0, kMagicV1.size()) == kMagicV1;
  if (!v1 && bytes.substr(0, kMagic.size()) != kMagic) {
    return absl::InvalidArgumentError("not a ROAR model (bad magic)");
  }
  internal::ByteReader r(bytes.substr(kMagic.size()));
  const std::string name = r.Str();
  const auto nparams = r.Pod<uint64_t>();
  for (uint64_t i = 0; i < nparams && r.ok(); ++i) {
    r.Str();
    r.Str();
  }
  Model::Common common;
  const auto kind = r.Pod<int32_t>();
  if (kind != 0 && kind != 1) return absl::InvalidArgumentError("corrupt model: bad kind");
  common.vocabulary.kind = static_cast<TensorKind>(kind);
  common.vocabulary.objects = ReadNames(r);
  common.vocabulary.actions = ReadNames(r);
  common.vocabulary.roles = ReadNames(r);
  const auto nknown = r.Pod<uint64_t>();
  if (!r.ok() || nknown > bytes.size()) return absl::InvalidArgumentError("corrupt model header");
  common.known.resize(nknown);
  for (auto& k : common.known) k = r.Pod<uint64_t>();
  common.calib_scale = r.Pod<double>();
  common.calib_offset = r.Pod<double>();
  if (!v1) {
    common.calib_low = r.Pod<double>();
    common.calib_high = r.Pod<double>();
    common.knot_decisions = r.Doubles();
    common.knot_logits = r.Doubles();
    common.object_evidence = r.Doubles();
    common.column_evidence = r.Doubles();
    if (common.object_evidence.size() != common.vocabulary.objects.size() ||
        common.column_evidence.size() !=
            common.vocabulary.actions.size() * common.vocabulary.roles.size()) {
      return absl::InvalidArgumentError("corrupt model: evidence sizes do not match");
    }
    if (common.knot_decisions.size() != common.knot_logits.size() ||
        !std::is_sorted(common.knot_decisions.begin(), common.knot_decisions.end())) {
      return absl::InvalidArgumentError("corrupt model: bad calibration knots");
    }
  }
  const std::string payload = r.Str();
  if (!r.ok() || !r.done()) return absl::InvalidArgumentError("corrupt or truncated model");
  auto learner = MakeLearner(name);
  if (!learner.ok()) return learner.status();
  return (*learner)->Load(payload, std::move(common));
}

absl::StatusOr<std::unique_ptr<Model>> LoadModelFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return absl::NotFoundError(absl::StrCat("cannot read model file ", path));
  std::stringstream s;
  s << f.rdbuf();
  auto model = LoadModel(s.str());
  if (!model.ok()) {
    return absl::Status(model.status().code(), absl::StrCat(path, ": ", model.status().message()));
  }
  return model;
}

}  // namespace roar::learners
