// The WordNet noun lexicon: a reader of index.noun, data.noun and noun.exc
// (the WordNet 3.0 database format, wndb(5WN)), sense choice and features.
#include "roar/learners/lexicon.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace roar::learners {

// The lexicographer files of nouns, by number (lexnames(5WN)).
constexpr std::array<const char*, 29> kLexfiles = {
    "adj.all",        "adj.pert",       "adv.all",          "noun.Tops",
    "noun.act",       "noun.animal",    "noun.artifact",    "noun.attribute",
    "noun.body",      "noun.cognition", "noun.communication", "noun.event",
    "noun.feeling",   "noun.food",      "noun.group",       "noun.location",
    "noun.motive",    "noun.object",    "noun.person",      "noun.phenomenon",
    "noun.plant",     "noun.possession", "noun.process",    "noun.quantity",
    "noun.relation",  "noun.shape",     "noun.state",       "noun.substance",
    "noun.time"};

struct Lexicon::Data {
  struct Synset {
    std::vector<std::string> words;
    std::vector<SenseId> hypernyms, parts, substances;
    std::string gloss;
    std::string name;  // "lemma.n.NN"
    int lexfile = 0;
    int depth = 0;
  };
  std::vector<Synset> synsets;
  // Lemma (lower case, '_' for spaces) → senses, most frequent first.
  std::unordered_map<std::string, std::vector<SenseId>> index;
  // Inflected form → base forms (noun.exc).
  std::unordered_map<std::string, std::vector<std::string>> exceptions;
};

namespace {

absl::Status Malformed(const std::string& path, size_t line, std::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(path, ":", line, ": ", std::string(what)));
}

// Lower case, with spaces and hyphens as '_' (index.noun's form of a lemma).
std::string Normalise(std::string_view word) {
  std::string out;
  out.reserve(word.size());
  for (char c : word) {
    if (c == ' ' || c == '-') {
      out += '_';
    } else {
      out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  // Trim '_' at both ends and fold runs of them.
  std::string folded;
  for (char c : out) {
    if (c == '_' && (folded.empty() || folded.back() == '_')) continue;
    folded += c;
  }
  while (!folded.empty() && folded.back() == '_') folded.pop_back();
  return folded;
}

// Reads every non-licence line of a database file (licence lines start with a space).
absl::StatusOr<std::vector<std::string>> ReadLines(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) {
    return absl::NotFoundError(absl::StrCat("cannot read ", path,
                                            " (the WordNet database; Debian package wordnet-base)"));
  }
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(f, line)) lines.push_back(std::move(line));
  return lines;
}

}  // namespace

std::string Lexicon::DefaultDir() {
  if (const char* dir = std::getenv("ROAR_WORDNET_DIR"); dir != nullptr && *dir != '\0') {
    return dir;
  }
  return "/usr/share/wordnet";
}

Lexicon::Lexicon(std::unique_ptr<Data> data) : data_(std::move(data)) {}
Lexicon::~Lexicon() = default;

absl::StatusOr<std::shared_ptr<const Lexicon>> Lexicon::Open(const std::string& dir) {
  auto data = std::make_unique<Data>();
  const std::string data_path = dir + "/data.noun";
  const std::string index_path = dir + "/index.noun";
  const std::string exc_path = dir + "/noun.exc";
  auto data_lines = ReadLines(data_path);
  if (!data_lines.ok()) return data_lines.status();
  auto index_lines = ReadLines(index_path);
  if (!index_lines.ok()) return index_lines.status();
  auto exc_lines = ReadLines(exc_path);
  if (!exc_lines.ok()) return exc_lines.status();

  // data.noun: offset lex_filenum ss_type w_cnt word lex_id ... p_cnt
  // [ptr_symbol offset pos source/target]... | gloss
  struct Pending {
    std::vector<uint64_t> hypernyms, parts, substances;
  };
  std::vector<Pending> pending;
  std::unordered_map<uint64_t, SenseId> by_offset;
  for (size_t n = 0; n < data_lines->size(); ++n) {
    const std::string& line = (*data_lines)[n];
    if (line.empty() || line[0] == ' ') continue;
    const size_t bar = line.find(" | ");
    std::istringstream in(line.substr(0, bar));
    uint64_t offset = 0;
    int lexfile = 0;
    std::string ss_type, w_cnt_hex;
    if (!(in >> offset >> lexfile >> ss_type >> w_cnt_hex)) {
      return Malformed(data_path, n + 1, "expected 'offset lex_filenum ss_type w_cnt'");
    }
    if (lexfile < 0 || lexfile >= static_cast<int>(kLexfiles.size())) {
      return Malformed(data_path, n + 1, absl::StrCat("unknown lexicographer file ", lexfile));
    }
    char* end = nullptr;
    const long w_cnt = std::strtol(w_cnt_hex.c_str(), &end, 16);
    if (end == w_cnt_hex.c_str() || *end != '\0' || w_cnt <= 0) {
      return Malformed(data_path, n + 1, absl::StrCat("bad word count '", w_cnt_hex, "'"));
    }
    Data::Synset synset;
    synset.lexfile = lexfile;
    for (long w = 0; w < w_cnt; ++w) {
      std::string word, lex_id;
      if (!(in >> word >> lex_id)) return Malformed(data_path, n + 1, "truncated word list");
      synset.words.push_back(std::move(word));
    }
    int p_cnt = 0;
    if (!(in >> p_cnt) || p_cnt < 0) return Malformed(data_path, n + 1, "expected a pointer count");
    Pending ptrs;
    for (int p = 0; p < p_cnt; ++p) {
      std::string symbol, pos, source_target;
      uint64_t target = 0;
      if (!(in >> symbol >> target >> pos >> source_target)) {
        return Malformed(data_path, n + 1, "truncated pointer list");
      }
      if (pos != "n") continue;
      if (symbol == "@" || symbol == "@i") {
        ptrs.hypernyms.push_back(target);
      } else if (symbol == "%p") {
        ptrs.parts.push_back(target);
      } else if (symbol == "%s") {
        ptrs.substances.push_back(target);
      }
    }
    if (bar != std::string::npos) {
      synset.gloss = line.substr(bar + 3);
      while (!synset.gloss.empty() && synset.gloss.back() == ' ') synset.gloss.pop_back();
    }
    const auto id = static_cast<SenseId>(data->synsets.size());
    if (!by_offset.emplace(offset, id).second) {
      return Malformed(data_path, n + 1, absl::StrCat("synset ", offset, " appears twice"));
    }
    data->synsets.push_back(std::move(synset));
    pending.push_back(std::move(ptrs));
  }
  if (data->synsets.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(data_path, ": no synsets"));
  }
  const auto resolve = [&](const std::vector<uint64_t>& offsets, std::vector<SenseId>* out) {
    for (uint64_t o : offsets) {
      auto it = by_offset.find(o);
      if (it != by_offset.end()) out->push_back(it->second);
    }
  };
  for (size_t i = 0; i < pending.size(); ++i) {
    resolve(pending[i].hypernyms, &data->synsets[i].hypernyms);
    resolve(pending[i].parts, &data->synsets[i].parts);
    resolve(pending[i].substances, &data->synsets[i].substances);
  }

  // Depths: the shortest hypernym path to a root, iterated to a fixed point
  // (the hypernym graph is a DAG of depth < 30).
  constexpr int kUnset = std::numeric_limits<int>::max() / 2;
  for (auto& s : data->synsets) s.depth = s.hypernyms.empty() ? 0 : kUnset;
  for (bool changed = true; changed;) {
    changed = false;
    for (auto& s : data->synsets) {
      for (SenseId h : s.hypernyms) {
        const int d = data->synsets[static_cast<size_t>(h)].depth + 1;
        if (d < s.depth) {
          s.depth = d;
          changed = true;
        }
      }
    }
  }
  for (auto& s : data->synsets) {
    if (s.depth >= kUnset) s.depth = 0;  // a hypernym cycle: treat as a root
  }

  // index.noun: lemma pos synset_cnt p_cnt [ptr_symbol]... sense_cnt
  // tagsense_cnt synset_offset...
  for (size_t n = 0; n < index_lines->size(); ++n) {
    const std::string& line = (*index_lines)[n];
    if (line.empty() || line[0] == ' ') continue;
    std::istringstream in(line);
    std::string lemma, pos;
    int synset_cnt = 0, p_cnt = 0;
    if (!(in >> lemma >> pos >> synset_cnt >> p_cnt) || synset_cnt <= 0 || p_cnt < 0) {
      return Malformed(index_path, n + 1, "expected 'lemma pos synset_cnt p_cnt'");
    }
    std::string skip;
    for (int p = 0; p < p_cnt; ++p) in >> skip;
    int sense_cnt = 0, tagsense_cnt = 0;
    if (!(in >> sense_cnt >> tagsense_cnt)) {
      return Malformed(index_path, n + 1, "expected 'sense_cnt tagsense_cnt'");
    }
    std::vector<SenseId> senses;
    for (int s = 0; s < synset_cnt; ++s) {
      uint64_t offset = 0;
      if (!(in >> offset)) return Malformed(index_path, n + 1, "truncated synset list");
      auto it = by_offset.find(offset);
      if (it == by_offset.end()) {
        return Malformed(index_path, n + 1,
                         absl::StrCat("synset ", offset, " is not in ", data_path));
      }
      senses.push_back(it->second);
    }
    // A synset's name is its first word with that word's rank of the synset.
    for (size_t r = 0; r < senses.size(); ++r) {
      auto& s = data->synsets[static_cast<size_t>(senses[r])];
      if (s.name.empty() && Normalise(s.words.front()) == lemma) {
        s.name = absl::StrFormat("%s.n.%02d", lemma, r + 1);
      }
    }
    data->index.emplace(lemma, std::move(senses));
  }
  for (auto& s : data->synsets) {
    if (s.name.empty()) s.name = absl::StrCat(Normalise(s.words.front()), ".n.00");
  }

  for (size_t n = 0; n < exc_lines->size(); ++n) {
    std::istringstream in((*exc_lines)[n]);
    std::string inflected, base;
    if (!(in >> inflected)) continue;
    while (in >> base) data->exceptions[inflected].push_back(base);
  }
  return std::shared_ptr<const Lexicon>(std::make_shared<Lexicon>(std::move(data)));
}

size_t Lexicon::size() const { return data_->synsets.size(); }

std::vector<SenseId> Lexicon::Senses(std::string_view word) const {
  const std::string w = Normalise(word);
  if (w.empty()) return {};
  const auto find = [&](const std::string& lemma) -> const std::vector<SenseId>* {
    auto it = data_->index.find(lemma);
    return it == data_->index.end() ? nullptr : &it->second;
  };
  if (const auto* s = find(w)) return *s;
  // The noun exceptions (irregular plurals), then the suffix rules of
  // WordNet's morphology for nouns (morphy(7WN)).
  if (auto it = data_->exceptions.find(w); it != data_->exceptions.end()) {
    for (const auto& base : it->second) {
      if (const auto* s = find(base)) return *s;
    }
  }
  static constexpr std::array<std::pair<std::string_view, std::string_view>, 8> kRules = {{
      {"ses", "s"}, {"xes", "x"}, {"zes", "z"}, {"ches", "ch"},
      {"shes", "sh"}, {"men", "man"}, {"ies", "y"}, {"s", ""},
  }};
  for (const auto& [suffix, ending] : kRules) {
    if (w.size() > suffix.size() && w.ends_with(suffix) && !w.ends_with("ss")) {
      std::string base = w.substr(0, w.size() - suffix.size());
      base += ending;
      if (const auto* s = find(base)) return *s;
    }
  }
  return {};
}

namespace {

// Every ancestor of a sense (itself included) with its depth.
void Ancestors(const Lexicon::Data& data, SenseId sense, std::unordered_set<SenseId>* out) {
  std::vector<SenseId> stack = {sense};
  while (!stack.empty()) {
    const SenseId s = stack.back();
    stack.pop_back();
    if (!out->insert(s).second) continue;
    for (SenseId h : data.synsets[static_cast<size_t>(s)].hypernyms) stack.push_back(h);
  }
}

}  // namespace

double Lexicon::Similarity(SenseId a, SenseId b) const {
  if (a < 0 || b < 0) return 0.0;
  if (a == b) return 1.0;
  // Hypernym distances from each sense to every ancestor (breadth first).
  const auto distances = [&](SenseId from) {
    std::unordered_map<SenseId, int> dist{{from, 0}};
    std::vector<SenseId> frontier = {from};
    for (int d = 1; !frontier.empty(); ++d) {
      std::vector<SenseId> next;
      for (SenseId s : frontier) {
        for (SenseId h : data_->synsets[static_cast<size_t>(s)].hypernyms) {
          if (dist.emplace(h, d).second) next.push_back(h);
        }
      }
      frontier = std::move(next);
    }
    return dist;
  };
  const auto up_a = distances(a), up_b = distances(b);
  // Wu–Palmer through each common ancestor c, 2·N3 / (N1 + N2 + 2·N3) with
  // N1, N2 the distances of a and b to c and N3 = depth(c) + 1 (depths from
  // 1 at the root): the best one. At most 1, and 1 only for the same sense.
  double best = 0.0;
  for (const auto& [c, da] : up_a) {
    auto it = up_b.find(c);
    if (it == up_b.end()) continue;
    const double n3 = data_->synsets[static_cast<size_t>(c)].depth + 1;
    best = std::max(best, 2.0 * n3 / (da + it->second + 2.0 * n3));
  }
  return best;
}

std::string Lexicon::SenseName(SenseId sense) const {
  return data_->synsets.at(static_cast<size_t>(sense)).name;
}
std::string Lexicon::Lexfile(SenseId sense) const {
  return kLexfiles.at(static_cast<size_t>(data_->synsets.at(static_cast<size_t>(sense)).lexfile));
}
std::string Lexicon::Gloss(SenseId sense) const {
  return data_->synsets.at(static_cast<size_t>(sense)).gloss;
}
int Lexicon::Depth(SenseId sense) const {
  return data_->synsets.at(static_cast<size_t>(sense)).depth;
}
std::vector<SenseId> Lexicon::Hypernyms(SenseId sense) const {
  return data_->synsets.at(static_cast<size_t>(sense)).hypernyms;
}

std::vector<SenseId> Lexicon::HypernymChain(SenseId sense) const {
  std::vector<SenseId> chain;
  SenseId s = sense;
  while (true) {
    const auto& hypernyms = data_->synsets.at(static_cast<size_t>(s)).hypernyms;
    if (hypernyms.empty()) break;
    SenseId next = hypernyms.front();
    for (SenseId h : hypernyms) {
      if (Depth(h) < Depth(next)) next = h;
    }
    chain.push_back(next);
    s = next;
  }
  return chain;
}

std::vector<LexicalFeature> Lexicon::Features(SenseId sense) const {
  std::map<std::string, double> values;
  const auto put = [&](std::string name, double value) {
    auto [it, added] = values.emplace(std::move(name), value);
    if (!added) it->second = std::max(it->second, value);
  };
  std::unordered_set<SenseId> up;
  Ancestors(*data_, sense, &up);
  const double depth = std::max(1, Depth(sense));
  for (SenseId s : up) {
    const auto& synset = data_->synsets[static_cast<size_t>(s)];
    const double weight = s == sense ? 1.0 : synset.depth / depth;
    if (weight <= 0.0) continue;  // the root says nothing
    put(absl::StrCat("lex:is:", synset.name), weight);
    for (SenseId p : synset.parts) put(absl::StrCat("lex:part:", SenseName(p)), 0.5);
    for (SenseId p : synset.substances) put(absl::StrCat("lex:substance:", SenseName(p)), 0.5);
  }
  put(absl::StrCat("lex:file:", Lexfile(sense)), 1.0);
  std::vector<LexicalFeature> out;
  out.reserve(values.size());
  for (auto& [name, value] : values) out.push_back({name, value});
  return out;
}


std::vector<std::pair<std::string, std::string>> Lexicon::Variants(std::string_view name) const {
  std::vector<std::pair<std::string, std::string>> out;
  std::string base(name);
  if (const size_t dot = base.rfind('.');
      dot != std::string::npos && dot > 0 && base.size() - dot <= 3) {
    base.resize(dot);
    out.emplace_back(base, "it without its type tag");
  }
  // Case changes become word breaks: "CoffeeMachine" → "coffee_machine".
  std::string split;
  for (size_t i = 0; i < base.size(); ++i) {
    const auto c = static_cast<unsigned char>(base[i]);
    if (i > 0 && std::isupper(c) && std::islower(static_cast<unsigned char>(base[i - 1]))) {
      split += '_';
    }
    split += base[i];
  }
  const std::string n = Normalise(split);
  if (n != Normalise(base)) out.emplace_back(n, "its words");
  if (n.find('_') == std::string::npos) {
    // One run of letters: the split into a compound WordNet holds, the
    // longest first part first (both parts at least 3 letters).
    for (size_t i = n.size() >= 3 ? n.size() - 3 : 0; i >= 3; --i) {
      std::string compound = n.substr(0, i) + "_" + n.substr(i);
      if (data_->index.count(compound) != 0) {
        out.emplace_back(std::move(compound), "the compound");
        break;
      }
    }
    // Else two words run together ("spraybottle"): the head word, the
    // longest last part that is a noun after a first part that is one too.
    for (size_t i = 2; i + 3 <= n.size(); ++i) {
      if (data_->index.count(n.substr(0, i)) != 0 && data_->index.count(n.substr(i)) != 0) {
        out.emplace_back(n.substr(i), "its head word");
        break;
      }
    }
  }
  if (const size_t last = n.rfind('_'); last != std::string::npos) {
    out.emplace_back(n.substr(last + 1), "its head word");
  }
  return out;
}

LexicalEntry Lexicon::Lookup(std::string_view name, std::string_view category,
                             std::span<const SenseId> context) const {
  LexicalEntry entry;
  entry.name = std::string(name);
  entry.category = std::string(category);
  std::string word = entry.name;
  std::string why;
  std::vector<SenseId> senses = Senses(name);
  if (senses.empty()) {
    // Forms of the name WordNet may know, in order: without a type tag
    // ("egg.o"), split at case changes ("CoffeeMachine"), split into a
    // compound WordNet holds ("remotecontrol" → remote_control), and the
    // head word of a compound it lacks ("tennis racket" → racket).
    for (const auto& [form, how] : Variants(name)) {
      senses = Senses(form);
      if (!senses.empty()) {
        word = form;
        why = absl::StrCat("WordNet does not know '", entry.name, "'; took ", how, " '", form, "'");
        break;
      }
    }
  }
  if (senses.empty() && !category.empty()) {
    senses = Senses(category);
    if (!senses.empty()) {
      entry.from_category = true;
      word = entry.category;
      why = absl::StrCat("WordNet does not know '", entry.name, "'; took its category '",
                         entry.category, "'");
    }
  }
  if (senses.empty()) {
    entry.note = category.empty() ? absl::StrCat("WordNet does not know '", entry.name, "'")
                                  : absl::StrCat("WordNet knows neither '", entry.name,
                                                 "' nor its category '", entry.category, "'");
    return entry;
  }
  entry.senses = static_cast<int>(senses.size());
  SenseId chosen = senses.front();
  std::string how = senses.size() == 1 ? "its only sense" : "the most frequent of its senses";
  if (senses.size() > 1 && !context.empty()) {
    // The most frequent sense of a kind (lexicographer file) the known
    // objects are of: a pumpkin among foods is the food, among plants the
    // plant. Nearest-neighbour similarity is no guide here: one known
    // person makes every chair a chairman.
    std::set<int> kinds;
    for (SenseId c : context) kinds.insert(data_->synsets.at(static_cast<size_t>(c)).lexfile);
    for (SenseId s : senses) {
      if (kinds.count(data_->synsets[static_cast<size_t>(s)].lexfile) != 0) {
        chosen = s;
        how = absl::StrFormat("the most frequent of its %d senses of a kind the known objects are",
                              senses.size());
        break;
      }
    }
  }
  entry.sense = chosen;
  entry.sense_name = SenseName(chosen);
  entry.lexfile = Lexfile(chosen);
  for (SenseId h : HypernymChain(chosen)) entry.hypernyms.push_back(SenseName(h));
  entry.note = absl::StrCat(why.empty() ? "" : why + "; ", "'", word, "' is ", entry.sense_name,
                            " (", entry.lexfile, "), ", how);
  return entry;
}

bool IsLexicalFeature(std::string_view feature) { return feature.starts_with("lex:"); }

absl::StatusOr<LexiconReport> AddLexicalFeatures(
    const Lexicon& lexicon, RelationTensor* tensor,
    const std::map<std::string, std::string>& categories, double scale) {
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    return absl::InvalidArgumentError(absl::StrCat("lexicon scale must be > 0, got ", scale));
  }
  const int32_t n = tensor->objects().size();
  std::vector<bool> has_cells(static_cast<size_t>(n), false);
  for (const auto& c : tensor->cells()) has_cells[static_cast<size_t>(c.key.object)] = true;
  const auto category_of = [&](const std::string& name) -> std::string_view {
    auto it = categories.find(name);
    return it == categories.end() ? std::string_view() : std::string_view(it->second);
  };

  // First pass: each object's most frequent sense.
  LexiconReport report;
  report.entries.reserve(static_cast<size_t>(n));
  for (int32_t o = 0; o < n; ++o) {
    const std::string& name = tensor->objects().Name(o);
    report.entries.push_back(lexicon.Lookup(name, category_of(name)));
  }
  // The context: the distinct first senses of the objects with evidence (at
  // most 256, the first ones by object id, which keeps the choice cheap and
  // reproducible).
  std::vector<SenseId> context;
  std::unordered_set<SenseId> seen;
  for (int32_t o = 0; o < n && context.size() < 256; ++o) {
    const SenseId s = report.entries[static_cast<size_t>(o)].sense;
    if (has_cells[static_cast<size_t>(o)] && s >= 0 && seen.insert(s).second) {
      context.push_back(s);
    }
  }
  // Second pass: an ambiguous word takes the sense most like the others.
  for (int32_t o = 0; o < n; ++o) {
    auto& entry = report.entries[static_cast<size_t>(o)];
    if (entry.senses > 1) {
      std::vector<SenseId> others;
      others.reserve(context.size());
      for (SenseId s : context) {
        if (s != entry.sense) others.push_back(s);
      }
      entry = lexicon.Lookup(entry.name, entry.category, others);
    }
    if (entry.sense < 0) {
      report.unknown.push_back(entry.name);
      continue;
    }
    if (entry.from_category) report.by_category.push_back(entry.name);
    for (const auto& f : lexicon.Features(entry.sense)) {
      if (auto st = tensor->SetFeature(entry.name, f.name, f.value * scale); !st.ok()) return st;
    }
  }
  return report;
}

}  // namespace roar::learners
