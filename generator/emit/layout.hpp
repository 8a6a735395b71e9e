// The layout of generated statements: one place decides where a line ends.
// A statement is `head expression tail` (`const Scalar t3 = ` ... `;`,
// `if (` ... `) {`); one longer than kLineWidth columns is broken after an
// operator, at the shallowest parenthesis depth the line offers, and
// continued eight columns further in.
#pragma once

#include <string>
#include <vector>

namespace ctrlgen {

constexpr size_t kLineWidth = 120;

// The statement's lines, each ending in '\n'. `indent` starts the first line
// (and `head` follows it).
std::string statement(const std::string& indent, const std::string& head, const std::string& expression,
                      const std::string& tail);

// Text from a spec made safe inside a `//` comment: control characters (a
// newline would end the comment and let the rest be code) become spaces,
// and a backslash that would end the line (and continue the comment onto
// the next, swallowing it) is followed by a period.
std::string comment_safe(const std::string& text);

// `// text` as lines of at most kLineWidth columns, broken between words
// (text made comment_safe first).
std::string comment(const std::string& indent, const std::string& text);

// The names of an enumeration, `name = 0, ...`, as `head ... tail` lines.
std::string enumeration(const std::string& head, const std::vector<std::string>& names, const std::string& tail);

}  // namespace ctrlgen
