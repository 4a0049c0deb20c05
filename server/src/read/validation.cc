// Input checks for the services.
#include "read/validation.h"

#include <cmath>
#include <cstdio>

#include "absl/strings/str_cat.h"

namespace roar::server {
namespace {

// Decodes the UTF-8 code point at s[i] into *cp; its length in bytes, or 0
// if the bytes there are not valid UTF-8 (overlong forms, surrogates and
// values above U+10FFFF included).
size_t DecodeUtf8(const std::string& s, size_t i, char32_t* cp) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const size_t left = s.size() - i;
  const unsigned char c = b(0);
  if (c < 0x80) {
    *cp = c;
    return 1;
  }
  size_t n = 0;
  char32_t v = 0, min = 0;
  if ((c & 0xe0) == 0xc0) {
    n = 2, v = c & 0x1f, min = 0x80;
  } else if ((c & 0xf0) == 0xe0) {
    n = 3, v = c & 0x0f, min = 0x800;
  } else if ((c & 0xf8) == 0xf0) {
    n = 4, v = c & 0x07, min = 0x10000;
  } else {
    return 0;
  }
  if (left < n) return 0;
  for (size_t k = 1; k < n; ++k) {
    if ((b(k) & 0xc0) != 0x80) return 0;
    v = (v << 6) | (b(k) & 0x3f);
  }
  if (v < min || v > 0x10ffff || (v >= 0xd800 && v <= 0xdfff)) return 0;
  *cp = v;
  return n;
}

bool IsC0Control(char32_t c) { return c < 0x20 || c == 0x7f; }
bool IsControl(char32_t c) { return IsC0Control(c) || (c >= 0x80 && c <= 0x9f); }

// Unicode's format characters (general category Cf) and the line and
// paragraph separators: invisible, so that two names that look the same
// would differ.
bool IsInvisible(char32_t c) {
  static constexpr std::pair<char32_t, char32_t> kRanges[] = {
      {0x00ad, 0x00ad},   {0x0600, 0x0605},   {0x061c, 0x061c},   {0x06dd, 0x06dd},
      {0x070f, 0x070f},   {0x08e2, 0x08e2},   {0x180e, 0x180e},   {0x200b, 0x200f},
      {0x2028, 0x202e},   {0x2060, 0x2064},   {0x2066, 0x206f},   {0xfeff, 0xfeff},
      {0xfff9, 0xfffb},   {0x110bd, 0x110bd}, {0x110cd, 0x110cd}, {0x13430, 0x1343f},
      {0x1bca0, 0x1bca3}, {0x1d173, 0x1d17a}, {0xe0001, 0xe0001}, {0xe0020, 0xe007f}};
  for (const auto& [lo, hi] : kRanges) {
    if (c >= lo && c <= hi) return true;
  }
  return false;
}

std::string CodePoint(char32_t c) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "U+%04X", static_cast<unsigned>(c));
  return buf;
}

// The whole rule with `strict`; else what every name ever stored has met
// (the earlier rule: no surrounding blanks, no C0 control, at most 200
// characters), so that C1 controls and invisible characters stored before
// the current rule can still be looked up.
absl::Status Check(absl::FunctionRef<std::string()> field, const std::string& value, bool strict) {
  if (value.empty()) return absl::InvalidArgumentError(absl::StrCat(field(), ": must not be empty"));
  size_t characters = 0;
  for (size_t i = 0; i < value.size();) {
    char32_t c = 0;
    const size_t n = DecodeUtf8(value, i, &c);
    if (n == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(field(), ": not valid UTF-8 (at byte ", i, ")"));
    }
    ++characters;
    if (strict ? IsControl(c) : IsC0Control(c)) {
      return absl::InvalidArgumentError(absl::StrCat(field(), ": contains the control character ",
                                                     CodePoint(c), " (character ", characters,
                                                     ")"));
    }
    if (strict && IsInvisible(c)) {
      return absl::InvalidArgumentError(
          absl::StrCat(field(), ": contains the invisible formatting character ", CodePoint(c),
                       " (character ", characters, ")"));
    }
    i += n;
  }
  if (characters > kMaxNameLength) {
    return absl::InvalidArgumentError(absl::StrCat(field(), ": ", characters,
                                                   " characters; at most ", kMaxNameLength));
  }
  if (value.front() == ' ' || value.back() == ' ') {
    return absl::InvalidArgumentError(
        absl::StrCat(field(), ": '", value, "' has surrounding blanks"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckName(absl::FunctionRef<std::string()> field, const std::string& value) {
  return Check(field, value, /*strict=*/true);
}

absl::Status CheckName(const std::string& field, const std::string& value) {
  return CheckName([&] { return field; }, value);
}

absl::Status CheckLookupName(absl::FunctionRef<std::string()> field, const std::string& value) {
  return Check(field, value, /*strict=*/false);
}

absl::Status CheckLookupName(const std::string& field, const std::string& value) {
  return CheckLookupName([&] { return field; }, value);
}

absl::Status CheckUnit(const std::string& field, double value) {
  if (!std::isfinite(value) || value < 0 || value > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", value, " is not a number in [0, 1]"));
  }
  return absl::OkStatus();
}

absl::Status CheckBatch(const std::string& field, size_t size, size_t limit) {
  if (size > limit) {
    return absl::InvalidArgumentError(
        absl::StrCat(field, ": ", size, " items exceed the limit of ", limit, " per request"));
  }
  return absl::OkStatus();
}

}  // namespace roar::server
