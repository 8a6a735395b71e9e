#include "spec/expression_checks.hpp"

#include "symbolic/definition.hpp"
#include "symbolic/functions.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <unordered_map>
#include <utility>
#include <vector>

namespace ctrlgen {

namespace {

// The length of the UTF-8 sequence that starts with byte c (1 for a stray
// continuation byte: the reader has checked the file is UTF-8, this only
// keeps the column count going).
size_t sequence_length(unsigned char c) {
    if (c >= 0xF0) return 4;
    if (c >= 0xE0) return 3;
    if (c >= 0xC0) return 2;
    return 1;
}

unsigned code_point(const std::string& text, size_t at, size_t length) {
    const auto byte = [&](size_t i) { return static_cast<unsigned char>(text[at + i]); };
    if (length == 1) return byte(0);
    unsigned value = byte(0) & (0x7Fu >> length);
    for (size_t i = 1; i < length && at + i < text.size(); ++i) value = (value << 6) | (byte(i) & 0x3Fu);
    return value;
}

// The text of an expression for a message about its nesting: the whole of
// it when short, its start otherwise (an 8,000-deep rate is 40 kB).
std::string excerpt(const std::string& text) {
    constexpr size_t kShown = 60;
    if (text.size() <= kShown + 20) return "`" + text + "`";
    size_t end = kShown;
    while (end > 0 && (static_cast<unsigned char>(text[end]) & 0xC0) == 0x80) --end;  // not inside a character
    return "`" + text.substr(0, end) + "...` (" + std::to_string(text.size()) + " bytes)";
}

bool has_control_character(const std::string& text) {
    for (char c : text)
        if (c == 0x7F || (static_cast<unsigned char>(c) < 0x20 && c != ' ' && c != '\t' && c != '\n' && c != '\r'))
            return true;
    return false;
}

struct TooDeep {};

// The height of e's tree below a node `level` operations from the root;
// throws TooDeep as soon as a path is longer than kMaxExpressionDepth, so
// that this recursion never goes deeper than the limit itself. A definition
// counts as its expression written out; heights are memoized by node (the
// ex kept alive with it, so that an address is never reused for another
// node), so that definitions shared by many expressions are walked once.
class DepthWalk {
public:
    int height(const GiNaC::ex& e, int level) {
        if (level > kMaxExpressionDepth) throw TooDeep{};
        if (GiNaC::is_exactly_a<definition>(e))
            return memoized(e, level, [&] { return height(GiNaC::ex_to<definition>(e).expression(), level); });
        if (e.nops() == 0) return 0;
        return memoized(e, level, [&] {
            int tallest = 0;
            for (size_t i = 0; i < e.nops(); ++i) tallest = std::max(tallest, height(e.op(i), level + 1));
            return tallest + 1;
        });
    }

private:
    std::unordered_map<const GiNaC::basic*, std::pair<GiNaC::ex, int>> known_;

    template <typename Compute>
    int memoized(const GiNaC::ex& e, int level, Compute compute) {
        const GiNaC::basic* node = &GiNaC::ex_to<GiNaC::basic>(e);
        const auto it = known_.find(node);
        const int h = it != known_.end() ? it->second.second : compute();
        if (level + h > kMaxExpressionDepth) throw TooDeep{};
        if (it == known_.end()) known_.emplace(node, std::make_pair(e, h));
        return h;
    }
};

}  // namespace

void check_expression_characters(const std::string& text, const Location& where, const std::string& context) {
    size_t column = 1;
    for (size_t at = 0; at < text.size(); ++column) {
        const auto c = static_cast<unsigned char>(text[at]);
        const size_t length = sequence_length(c);
        const bool whitespace = c == ' ' || c == '\t' || c == '\n' || c == '\r';
        if (c >= 0x80 || c == 0x7F || (c < 0x20 && !whitespace)) {
            // A control character is named by its code only: printed, it
            // could move the terminal's cursor or end the message's line.
            const bool printable = c >= 0x80 && !has_control_character(text);
            const std::string character = printable ? "`" + text.substr(at, length) + "` " : "";
            throw SpecError(where, context + ": the character " + character +
                                       fmt::format("(U+{:04X})", code_point(text, at, length)) + " at column " +
                                       std::to_string(column) +
                                       " is not part of the expression language (names, numbers and operators "
                                       "are ASCII)" + (printable ? " in `" + text + "`" : ""));
        }
        at += length;
    }
}

// GiNaC's parser recurses once per open bracket, and a sign in front of an
// operand takes the rest of its bracket with it (`x*-y*-z` nests twice), so
// a sign stays open until its bracket closes or a comma ends the argument.
void check_expression_nesting(const std::string& text, const Location& where, const std::string& context) {
    std::vector<int> signs{0};  // open signs, per open bracket
    int depth = 0;              // open brackets and open signs
    bool after_operand = false;
    size_t column = 0;
    for (size_t at = 0; at < text.size(); ++at) {
        const char c = text[at];
        if ((static_cast<unsigned char>(c) & 0xC0) != 0x80) ++column;
        if (c == ' ' || c == '\t' || c == '\n' || c == '\r') continue;
        if (c == '(' || c == '[' || c == '{') {
            signs.push_back(0);
            ++depth;
            after_operand = false;
        } else if (c == ')' || c == ']' || c == '}' || c == ',') {
            depth -= signs.back();
            signs.back() = 0;
            if (c != ',' && signs.size() > 1) signs.pop_back(), --depth;  // unmatched: GiNaC reports it
            after_operand = c != ',';
        } else if ((c == '-' || c == '+') && !after_operand) {
            ++signs.back();
            ++depth;
        } else {
            after_operand = std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.';
        }
        if (depth > kMaxExpressionNesting)
            throw SpecError(where, context + ": the expression is nested more than " +
                                       std::to_string(kMaxExpressionNesting) + " levels deep (at column " +
                                       std::to_string(column) +
                                       "; each parenthesis, function call and leading sign opens a level): " +
                                       excerpt(text));
    }
}

void check_expression_depth(const GiNaC::ex& e, const std::string& text, const Location& where,
                            const std::string& context) {
    try {
        DepthWalk().height(e, 0);
    } catch (const TooDeep&) {
        throw SpecError(where, context + ": the expression is more than " + std::to_string(kMaxExpressionDepth) +
                                   " operations deep with the definitions it uses written out (a definition of a "
                                   "definition of ... nests as deep as all of them): " + excerpt(text));
    }
}

namespace {

struct Token {
    enum Kind { number, name, symbol } kind;
    std::string text;
};

std::vector<Token> tokens_of(const std::string& text) {
    std::vector<Token> out;
    for (size_t i = 0; i < text.size();) {
        const unsigned char c = static_cast<unsigned char>(text[i]);
        if (std::isspace(c)) {
            ++i;
        } else if (std::isdigit(c) || (c == '.' && i + 1 < text.size() && std::isdigit(static_cast<unsigned char>(text[i + 1])))) {
            const size_t start = i;
            while (i < text.size() && (std::isalnum(static_cast<unsigned char>(text[i])) || text[i] == '.' ||
                                       ((text[i] == '+' || text[i] == '-') && (text[i - 1] == 'e' || text[i - 1] == 'E'))))
                ++i;
            out.push_back({Token::number, text.substr(start, i - start)});
        } else if (std::isalpha(c) || c == '_') {
            const size_t start = i;
            while (i < text.size() && (std::isalnum(static_cast<unsigned char>(text[i])) || text[i] == '_')) ++i;
            out.push_back({Token::name, text.substr(start, i - start)});
        } else {
            out.push_back({Token::symbol, std::string(1, text[i])});
            ++i;
        }
    }
    return out;
}

bool is(const std::vector<Token>& t, size_t i, const char* s) {
    return i < t.size() && t[i].kind == Token::symbol && t[i].text == s;
}
bool is_sign(const std::vector<Token>& t, size_t i) { return is(t, i, "+") || is(t, i, "-"); }
bool is_operator(const std::vector<Token>& t, size_t i) {
    return is_sign(t, i) || is(t, i, "*") || is(t, i, "/") || is(t, i, "^");
}

class SignBinder {
public:
    explicit SignBinder(std::vector<Token> tokens) : t_(std::move(tokens)) {}

    // The tokens from i up to the `)` that closes the level (or the end),
    // rewritten; i is left at that `)`.
    std::string sequence(size_t& i) {
        std::string out;
        bool after_operator = false;
        while (i < t_.size() && !is(t_, i, ")")) {
            if (after_operator && is_sign(t_, i)) {
                out += "(" + signed_operand(i) + ")";
                after_operator = false;
                continue;
            }
            after_operator = is_operator(t_, i);
            if (is(t_, i, "(")) {
                out += group(i);
                continue;
            }
            if (is(t_, i, ",")) after_operator = false;
            out += t_[i].text;
            ++i;
        }
        return out;
    }

private:
    // `( ... )` from the `(` at i; i is left after the `)`.
    std::string group(size_t& i) {
        ++i;
        std::string inner = sequence(i);
        const bool closed = is(t_, i, ")");
        if (closed) ++i;
        return "(" + inner + (closed ? ")" : "");
    }

    // A sign at i and what it binds: further signs, a primary, its powers.
    std::string signed_operand(size_t& i) {
        std::string out = t_[i].text;
        ++i;
        if (is_sign(t_, i)) return out + "(" + signed_operand(i) + ")";
        return out + power(i);
    }

    // A primary and the `^ operand` that follow it (right-associative; an
    // exponent may carry its own sign).
    std::string power(size_t& i) {
        std::string out = primary(i);
        while (is(t_, i, "^")) {
            out += "^";
            ++i;
            if (is_sign(t_, i)) out += "(" + signed_operand(i) + ")";
            else out += primary(i);
        }
        return out;
    }

    std::string primary(size_t& i) {
        if (i >= t_.size()) return "";
        if (is(t_, i, "(")) return group(i);
        if (t_[i].kind == Token::symbol) return "";  // malformed: GiNaC reports it
        std::string out = t_[i].text;
        ++i;
        if (out.size() && t_[i - 1].kind == Token::name && is(t_, i, "(")) out += group(i);  // a call
        return out;
    }

    std::vector<Token> t_;
};

}  // namespace

void check_function_nesting(const std::string& text, const Location& where, const std::string& context) {
    const std::vector<Token> tokens = tokens_of(text);
    std::vector<bool> open;  // per open parenthesis: a call's?
    int calls = 0;
    for (size_t i = 0; i < tokens.size(); ++i) {
        if (is(tokens, i, "(")) {
            const bool call = i > 0 && tokens[i - 1].kind == Token::name;
            // GiNaC's parser builds a call of no argument, and its evaluation crashes.
            if (call && is(tokens, i + 1, ")"))
                throw SpecError(where, context + ": `" + tokens[i - 1].text + "()` has no argument in `" + text + "`");
            open.push_back(call);
            calls += call;
            if (calls > kMaxFunctionNesting)
                throw SpecError(where, context + ": functions nested more than " + std::to_string(kMaxFunctionNesting) +
                                           " deep: the derivatives a law needs of such a nest grow with the fourth "
                                           "power of its depth");
        } else if (is(tokens, i, ")") && !open.empty()) {
            calls -= open.back();
            open.pop_back();
        }
    }
}

namespace {

// The number of arguments of the call whose `(` is token i: the commas at
// its own level, plus one.
size_t argument_count(const std::vector<Token>& tokens, size_t i) {
    size_t commas = 0;
    int depth = 0;
    for (size_t k = i; k < tokens.size(); ++k) {
        if (is(tokens, k, "(")) ++depth;
        else if (is(tokens, k, ")") && --depth == 0) break;
        else if (depth == 1 && is(tokens, k, ",")) ++commas;
    }
    return commas + 1;
}

}  // namespace

void check_function_calls(const std::string& text, const Location& where, const std::string& context) {
    const std::vector<Token> tokens = tokens_of(text);
    for (size_t i = 1; i < tokens.size(); ++i) {
        if (!is(tokens, i, "(") || tokens[i - 1].kind != Token::name) continue;
        const std::string& name = tokens[i - 1].text;
        const FunctionEntry* f = find_function(name);
        if (!f || !f->in_spec)
            throw SpecError(where, context + ": unknown function `" + name + "` in `" + text +
                                       "` (the expression language's functions are " + spec_function_list() + ")");
        const size_t count = argument_count(tokens, i);
        if (count != f->arity)
            throw SpecError(where, context + ": `" + name + "` takes " + std::to_string(f->arity) + " argument" +
                                       (f->arity == 1 ? "" : "s") + ", not " + std::to_string(count) + ", in `" + text +
                                       "`");
    }
}

std::string with_signs_bound(const std::string& text) {
    const std::vector<Token> tokens = tokens_of(text);
    bool any = false;
    for (size_t i = 1; i < tokens.size() && !any; ++i) any = is_operator(tokens, i - 1) && is_sign(tokens, i);
    if (!any) return text;  // the common case, and the user's own spelling in messages
    SignBinder binder(tokens);
    size_t i = 0;
    std::string out;
    while (i < tokens.size()) {
        out += binder.sequence(i);
        if (i < tokens.size()) {  // an unbalanced `)`: kept, GiNaC reports it
            out += ")";
            ++i;
        }
    }
    return out;
}

}  // namespace ctrlgen
