#include "mealassist/common/text.hpp"

#include <cstdio>

namespace mealassist {

namespace {

std::string escaped(unsigned char c) {
  if (c == '\t') return "\\t";
  if (c == '\n') return "\\n";
  if (c == '\\') return "\\\\";
  if (c >= 0x20 && c < 0x7F) return std::string(1, static_cast<char>(c));
  char buf[5];
  std::snprintf(buf, sizeof buf, "\\x%02X", static_cast<unsigned>(c));
  return buf;
}

}  // namespace

std::string printable_excerpt(std::string_view text, std::size_t max_chars) {
  std::string out;
  std::size_t i = 0;
  for (; i < text.size(); ++i) {
    const std::string e = escaped(static_cast<unsigned char>(text[i]));
    if (out.size() + e.size() > max_chars) break;
    out += e;
  }
  if (i < text.size()) out += "... (" + std::to_string(text.size()) + " bytes)";
  return out;
}

std::string html_escape(std::string_view text) {
  std::string o;
  o.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        o += "&amp;";
        break;
      case '<':
        o += "&lt;";
        break;
      case '>':
        o += "&gt;";
        break;
      case '"':
        o += "&quot;";
        break;
      default:
        o += c;
    }
  }
  return o;
}

}  // namespace mealassist
