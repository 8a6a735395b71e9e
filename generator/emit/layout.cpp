#include "emit/layout.hpp"

#include <vector>

namespace ctrlgen {

namespace {

// Where a line may break after expression[i]: after " + ", " - ", "*", "/",
// " && ", " || " and ", " (binary operators and argument separators), with
// the parenthesis depth there.
struct Break {
    size_t after;  // the line ends after this many characters
    int depth;
};

std::vector<Break> breaks_of(const std::string& e) {
    std::vector<Break> out;
    int depth = 0;
    for (size_t i = 0; i < e.size(); ++i) {
        const char c = e[i];
        if (c == '(') ++depth;
        else if (c == ')') --depth;
        const bool spaced = (c == '+' || c == '-' || c == '&' || c == '|') && i > 0 && e[i - 1] == ' ' && i + 1 < e.size() &&
                            (e[i + 1] == ' ' || ((c == '&' || c == '|') && e[i + 1] == c));
        if (spaced) out.push_back({e[i + 1] == ' ' ? i + 2 : i + 3, depth});
        else if ((c == '*' || c == '/') && i + 1 < e.size() && e[i + 1] != '/') out.push_back({i + 1, depth});
        else if (c == ',' && i + 1 < e.size() && e[i + 1] == ' ') out.push_back({i + 2, depth});
    }
    return out;
}

}  // namespace

std::string statement(const std::string& indent, const std::string& head, const std::string& expression,
                      const std::string& tail) {
    const std::string continuation = indent + "        ";
    std::string out, prefix = indent + head;
    const std::vector<Break> breaks = breaks_of(expression);
    size_t start = 0;
    while (prefix.size() + (expression.size() - start) + tail.size() > kLineWidth) {
        // The shallowest break that keeps this line within the width; the
        // last of those; none: the line stays long (a single long token).
        const size_t room = kLineWidth > prefix.size() ? kLineWidth - prefix.size() : 0;
        const Break* best = nullptr;
        for (const Break& b : breaks) {
            if (b.after <= start || b.after - start > room) continue;
            if (!best || b.depth < best->depth || (b.depth == best->depth && b.after > best->after)) best = &b;
        }
        if (!best) break;
        std::string line = expression.substr(start, best->after - start);
        while (!line.empty() && line.back() == ' ') line.pop_back();
        out += prefix + line + "\n";
        start = best->after;
        prefix = continuation;
    }
    return out + prefix + expression.substr(start) + tail + "\n";
}

std::string comment_safe(const std::string& text) {
    std::string out = text;
    for (char& c : out)
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
    size_t end = out.find_last_not_of(' ');
    if (end != std::string::npos && out[end] == '\\') out.insert(end + 1, ".");
    return out;
}

std::string comment(const std::string& indent, const std::string& unsafe) {
    const std::string text = comment_safe(unsafe);
    std::string out, line = indent + "//";
    size_t start = 0;
    while (start <= text.size()) {
        size_t end = text.find(' ', start);
        if (end == std::string::npos) end = text.size();
        const std::string word = text.substr(start, end - start);
        if (line.size() + 1 + word.size() > kLineWidth && line.size() > indent.size() + 2) {
            out += line + "\n";
            line = indent + "//";
        }
        line += " " + word;
        start = end + 1;
    }
    return out + line + "\n";
}

std::string enumeration(const std::string& head, const std::vector<std::string>& names, const std::string& tail) {
    std::string list;
    for (size_t i = 0; i < names.size(); ++i) list += (i ? ", " : "") + names[i] + " = " + std::to_string(i);
    return statement("", head, list, tail);
}

}  // namespace ctrlgen
