// The spec's expressions: text -> GiNaC expression over the spec's names, every
// refusal a SpecError naming the key, the text and what is wrong with it.
#include "spec/parse.hpp"

#include "spec/expression_checks.hpp"
#include "spec/spec_reader.hpp"

#include "symbolic/definition.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/functions.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/double_range.hpp"

#include <cctype>
#include <sstream>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// The name GiNaC's parser is given for a spec quantity called `I`.
const char* const kSpecI = "ctrlgen_spec_I";

// GiNaC's parser reads the names `Pi`, `Euler`, `Catalan` and `I` as its
// constants whatever the symbol table holds, and the emitter has no C++ for
// them; the expression language has one constant, `pi`, and no imaginary
// unit (a model is real). So the text is scanned for those names before it
// is parsed (numbers are skipped whole, so the `e` of 1e5 is not read as a
// name): the first three are refused, and `I`, a common name for an inertia,
// is the spec's own quantity, renamed for the parser; the text for GiNaC's
// parser is returned.
std::string spelled_for_ginac(const std::string& text, const symtab& table, const Location& where,
                              const std::string& context) {
    const auto word = [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; };
    std::string out;
    size_t copied = 0;
    for (size_t i = 0; i < text.size();) {
        const size_t start = i;
        if (!word(text[i])) {
            ++i;
            continue;
        }
        const bool number = std::isdigit(static_cast<unsigned char>(text[i]));
        while (i < text.size() && (word(text[i]) || (number && (text[i] == '.' || ((text[i] == '+' || text[i] == '-') &&
                                                                                     (text[i - 1] == 'e' || text[i - 1] == 'E'))))))
            ++i;
        const std::string name = text.substr(start, i - start);
        if (name == "Pi")
            throw SpecError(where, context + ": unknown name `Pi` in `" + text + "`: the constant is written `pi`");
        if (name == "Euler" || name == "Catalan")
            throw SpecError(where, context + ": unknown name `" + name + "` in `" + text +
                                       "`: the expression language has one constant, `pi` (write the number itself)");
        if (name == "I") {
            if (!table.count("I"))
                throw SpecError(where, context + ": unknown name `I` in `" + text +
                                           "` (the expression language has no imaginary unit)");
            out += text.substr(copied, start - copied) + kSpecI;
            copied = i;
        }
    }
    return out + text.substr(copied);
}

// Integer exponents GiNaC can take: its polynomial algorithms hold degrees
// in an int (x^(10^12) fails in gcd), and a power of a sum is expanded by
// the zero test and normal(), whose size grows with the exponent
// combinatorially ((x1 + x2 + fe + 1)^64 takes 40 s, (x1 + u)^1000000 runs
// out of memory).
constexpr long kLargestExponent = 1000;
constexpr long kLargestExponentOfASum = 32;

// An integer power whose exponent is beyond the bounds above, which cannot
// be derived with: a SpecError naming it.
void check_exponent(const ex& e, const std::string& text, const Location& where, const std::string& context) {
    const numeric exponent = ex_to<numeric>(e.op(1));
    const ex& base = e.op(0);
    const bool sum = is_a<add>(is_exactly_a<definition>(base) ? ex_to<definition>(base).expression() : base);
    const long bound = sum ? kLargestExponentOfASum : kLargestExponent;
    if (abs(exponent) > numeric(bound)) {
        std::ostringstream s;
        s << exponent;
        throw SpecError(where, context + ": the exponent " + s.str() + " in `" + text + "` is too large: at most " +
                                   std::to_string(bound) +
                                   (sum ? " for a power of a sum (the derivation expands it)" : " in magnitude"));
    }
}

// A list `{a, b}` (GiNaC's parser reads one) is not a number of the model,
// nor is an exponent beyond the bounds: a SpecError naming the part, else
// nothing.
void check_expression_shape(const ex& e, const std::string& text, const Location& where, const std::string& context) {
    // A definition was checked where it was read, and a walk into it would
    // meet the definitions it uses once per path through them.
    if (is_exactly_a<definition>(e)) return;
    if (is_a<lst>(e) || is_a<matrix>(e))
        throw SpecError(where, context + ": a list or matrix `" + text +
                                   "` is not a scalar expression (an expression here is one number)");
    if (is_a<power>(e) && is_a<numeric>(e.op(1))) check_exponent(e, text, where, context);
    for (size_t i = 0; i < e.nops(); ++i) check_expression_shape(e.op(i), text, where, context);
}

// A GiNaC expression over `table`; GiNaC's parse errors become SpecErrors
// that name the key, the unknown name or function, and the text. `pi` is
// the constant (no spec name can be `pi`).
// Every decimal of an expression (GiNaC's parser reads 1.5 as a float) as the
// exact rational its shortest form denotes, 3/2: with floats, terms that are
// equal cancel only up to rounding, and the checks that decide whether an
// expression is affine, constant or zero would see the rounding.
ex exact_numbers(const ex& e) {
    struct Exact : map_function {
        ex operator()(const ex& x) override {
            if (is_a<numeric>(x)) {
                const numeric& n = ex_to<numeric>(x);
                return n.is_real() && !n.is_rational() ? ex(exact_decimal(double_of(n))) : x;
            }
            return x.map(*this);
        }
    } exact;
    return exact(e);
}

ex parse_over(const symtab& table, const std::string& text, const Location& where, const std::string& context) {
    check_expression_characters(text, where, context);
    check_expression_nesting(text, where, context);
    check_function_nesting(text, where, context);
    check_function_calls(text, where, context);
    const std::string spelled = spelled_for_ginac(with_signs_bound(text), table, where, context);
    try {
        symtab with_pi = table;
        with_pi.emplace("pi", Pi);
        if (const auto i = table.find("I"); i != table.end()) with_pi.emplace(kSpecI, i->second);
        parser p(with_pi, true, spec_functions());
        const ex e = p(spelled);
        check_expression_depth(e, text, where, context);
        if (const auto bad = number_outside_double(e))
            throw SpecError(where, context + ": in `" + text + "` the number " + number_text(*bad) + " " + outside_double(*bad) +
                                       ": every number of the generated code is a double (rescale the spec's units)");
        check_expression_shape(e, text, where, context);
        return exact_numbers(e);
    } catch (const SpecError&) {
        throw;
    } catch (const std::exception& e) {
        std::string what = e.what();
        const auto bracket = what.find("\n[");
        if (bracket != std::string::npos) what = what.substr(0, bracket);
        const std::string unknown = "find_or_insert_symbol: symbol \"";
        if (what.rfind(unknown, 0) == 0) {
            const std::string name = what.substr(unknown.size(), what.find('"', unknown.size()) - unknown.size());
            throw SpecError(where, context + ": unknown name `" + name + "` in `" + text + "`");
        }
        const std::string no_function = "no function \"";
        const auto f = what.find(no_function);
        if (f != std::string::npos) {
            const auto end = what.find('"', f + no_function.size());
            const std::string name = what.substr(f + no_function.size(), end - f - no_function.size());
            throw SpecError(where, context + ": unknown function `" + name + "` (or wrong number of arguments) in `" +
                                       text + "`");
        }
        const auto colon = what.find(": ", what.find("column"));
        if (what.find("parse error") != std::string::npos && colon != std::string::npos)
            what = what.substr(colon + 2);
        throw SpecError(where, context + ": expression does not parse (" + what + "): `" + text + "`");
    }
}

}  // namespace

namespace spec_reading {

ex SpecReader::parse_with(const symtab& table, const std::string& text, const Location& where, const std::string& context) {
    return parse_over(table, text, where, context);
}

ex SpecReader::expression_key(const toml::table& t, const std::string& key, const std::string& owner) {
    const toml::node* node = t.get(key);
    if (!node) throw SpecError(at(line_of(t)), owner + ": missing key `" + key + "`");
    if (!node->is_string())
        throw SpecError(at(line_of(*node)), "key `" + key + "` of " + owner + " must be a string holding an expression");
    return parse_with(symbols_, std::string(**node->as_string()), at(line_of(*node)),
                      "key `" + key + "` of " + owner);
}

}  // namespace spec_reading

ex parse_expression(const Model& model, const std::string& text, const Location& where, const std::string& context) {
    symtab table;
    for (const Parameter& p : model.parameters) table[p.name] = p.symbol;
    for (const State& s : model.states) table[s.name] = s.symbol;
    for (const Variable& v : model.inputs) table[v.name] = v.symbol;
    for (const Variable& v : model.disturbances) table[v.name] = v.symbol;
    for (const Definition& d : model.definitions) table[d.name] = d.expr;
    for (const Output& o : model.outputs) table[o.name] = o.expr;
    return parse_over(table, text, where, context);
}

}  // namespace ctrlgen
