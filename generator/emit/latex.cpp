#include "emit/latex.hpp"

#include "symbolic/canonical.hpp"
#include "symbolic/functions.hpp"

#include <algorithm>
#include <set>
#include <sstream>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;

namespace {

const std::set<std::string> greek = {"alpha", "beta",  "gamma", "delta", "epsilon", "zeta",  "eta",   "theta",
                                     "iota",  "kappa", "lambda", "mu",   "nu",      "xi",    "pi",    "rho",
                                     "sigma", "tau",   "upsilon", "phi", "chi",     "psi",   "omega", "Gamma",
                                     "Delta", "Theta", "Lambda", "Xi",   "Pi",      "Sigma", "Phi",   "Psi",
                                     "Omega"};

std::string word(const std::string& w) {
    if (greek.count(w)) return "\\" + w;
    // Ag -> A_g: a capital letter with a lowercase tail, as areas and gains are written.
    if (w.size() > 1 && std::isupper(static_cast<unsigned char>(w[0])) &&
        std::all_of(w.begin() + 1, w.end(), [](char c) { return std::islower(static_cast<unsigned char>(c)); }))
        return std::string(1, w[0]) + "_{" + w.substr(1) + "}";
    if (w.size() > 1) return "\\mathrm{" + w + "}";
    return w;
}

std::string number_latex(const numeric& n) {
    std::ostringstream s;
    if (n.is_integer()) {
        s << n;
        return s.str();
    }
    if (n.is_rational()) {
        s << "\\frac{" << abs(n.numer()) << "}{" << n.denom() << "}";
        std::string text = n.is_negative() ? "-" : "";
        text += s.str();
        return text;
    }
    s << n.to_double();
    std::string t = s.str();
    const auto e = t.find('e');
    if (e != std::string::npos) t = t.substr(0, e) + " \\cdot 10^{" + std::to_string(std::stoi(t.substr(e + 1))) + "}";
    return t;
}

std::string print(const Term& t);

// A call as the function table spells it in LaTeX.
std::string call(const std::string& name, const std::vector<Term>& args) {
    const FunctionEntry* f = find_function(name);
    if (!f) throw std::logic_error("the function table has no function `" + name + "`");
    std::string s = f->latex_open;
    for (size_t i = 0; i < args.size(); ++i) s += (i ? ", " : "") + print(args[i]);
    return s + f->latex_close;
}

bool is_negative(const Term& t) {
    if (t.op == Term::Op::number) return t.value.is_negative();
    if (t.op == Term::Op::mul)
        for (const Term& a : t.args)
            if (a.op == Term::Op::number && a.value.is_negative()) return true;
    return false;
}

std::string product(const Term& t, bool flip) {
    numeric coefficient = flip ? -1 : 1;
    std::vector<std::string> top, bottom;
    std::vector<bool> bottom_sum;  // a bare sum: needs parentheses next to another factor
    for (const Term& a : t.args) {
        if (a.op == Term::Op::number) {
            coefficient *= a.value;
            continue;
        }
        if (a.op == Term::Op::power && a.value.is_negative()) {
            Term inverse = a;
            inverse.value = -a.value;
            const bool bare = inverse.value.is_equal(numeric(1));
            bottom.push_back(bare ? print(a.args[0]) : print(inverse));
            bottom_sum.push_back(bare && a.args[0].op == Term::Op::add);
            continue;
        }
        const std::string s = print(a);
        top.push_back(a.op == Term::Op::add ? "\\left(" + s + "\\right)" : s);
    }
    std::string sign = coefficient.is_negative() ? "-" : "";
    const numeric c = abs(coefficient);
    const numeric cn = c.is_rational() ? c.numer() : c, cd = c.is_rational() ? c.denom() : numeric(1);
    if (!cn.is_equal(numeric(1))) top.insert(top.begin(), number_latex(cn));
    if (!cd.is_equal(numeric(1))) bottom.insert(bottom.begin(), number_latex(cd)), bottom_sum.insert(bottom_sum.begin(), false);
    auto join = [](const std::vector<std::string>& parts) {
        std::string s;
        for (const auto& p : parts) s += (s.empty() ? "" : " ") + p;
        return s.empty() ? std::string("1") : s;
    };
    if (bottom.empty()) return sign + join(top);
    std::vector<std::string> clean_bottom;
    for (size_t i = 0; i < bottom.size(); ++i)
        clean_bottom.push_back(bottom_sum[i] && bottom.size() > 1 ? "\\left(" + bottom[i] + "\\right)" : bottom[i]);
    return sign + "\\frac{" + join(top) + "}{" + join(clean_bottom) + "}";
}

std::string print(const Term& t) {
    switch (t.op) {
        case Term::Op::number: return number_latex(t.value);
        case Term::Op::symbol: return latex_symbol(t.name);
        case Term::Op::add: {
            std::string s;
            for (const Term& a : t.args) {
                if (s.empty()) s = a.op == Term::Op::mul ? product(a, false) : print(a);
                else if (is_negative(a)) s += " - " + (a.op == Term::Op::number ? number_latex(-a.value) : product(a, true));
                else s += " + " + (a.op == Term::Op::mul ? product(a, false) : print(a));
            }
            return s;
        }
        case Term::Op::mul: return product(t, false);
        case Term::Op::power: {
            if (t.value.is_equal(numeric(1, 2))) return call("sqrt", t.args);
            if (t.value.is_negative()) {
                Term m;
                m.op = Term::Op::mul;
                m.args = {t};
                return product(m, false);
            }
            const Term& b = t.args[0];
            std::string base = print(b);
            if (b.op != Term::Op::symbol && !(b.op == Term::Op::number && b.value.is_integer() && !b.value.is_negative()) &&
                b.op != Term::Op::call)
                base = "\\left(" + base + "\\right)";
            return "{" + base + "}^{" + number_latex(t.value) + "}";
        }
        case Term::Op::call: return call(t.name, t.args);
        case Term::Op::relation: {
            std::string op = t.name == "<=" ? "\\le" : t.name == ">=" ? "\\ge" : t.name == "!=" ? "\\ne" : t.name;
            return print(t.args[0]) + " " + op + " " + print(t.args[1]);
        }
    }
    return {};
}

}  // namespace

std::string latex_symbol(const std::string& name) {
    std::vector<std::string> parts;
    std::string current;
    for (char c : name) {
        if (c == '_') {
            parts.push_back(current);
            current.clear();
        } else {
            current += c;
        }
    }
    parts.push_back(current);
    // Trailing digits of the first part are a subscript: x3 -> x_3, mu0 -> mu_0.
    std::string head = parts[0], digits;
    while (!head.empty() && std::isdigit(static_cast<unsigned char>(head.back()))) {
        digits.insert(digits.begin(), head.back());
        head.pop_back();
    }
    if (head.empty()) {
        head = digits;
        digits.clear();
    }
    std::vector<std::string> subscripts;
    if (!digits.empty()) subscripts.push_back(digits);
    for (size_t i = 1; i < parts.size(); ++i)
        if (!parts[i].empty()) subscripts.push_back(greek.count(parts[i]) ? "\\" + parts[i] : parts[i]);
    std::string s = word(head);
    if (!subscripts.empty()) {
        s += "_{";
        for (size_t i = 0; i < subscripts.size(); ++i) s += (i ? "," : "") + subscripts[i];
        s += "}";
    }
    return s;
}

std::string latex(const ex& e) { return print(to_term(e)); }

}  // namespace ctrlgen
