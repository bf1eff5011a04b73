// Text from files and the command line, made safe to echo in a message or an HTML page.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace mealassist {

/// At most max_chars characters of `text` for a message: bytes outside printable ASCII
/// (control characters, binary, DEL, non-ASCII) written as \xNN, tab and newline as \t and \n,
/// and "... (N bytes)" appended when it was cut. A 5 MB line becomes one short line.
std::string printable_excerpt(std::string_view text, std::size_t max_chars = 80);

/// `text` for HTML text and attribute values: & < > " as character references.
std::string html_escape(std::string_view text);

}  // namespace mealassist
