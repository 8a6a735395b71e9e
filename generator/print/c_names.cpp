#include "print/c_names.hpp"

#include "symbolic/calculus.hpp"

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <stdexcept>

namespace ctrlgen::print::c {

Scalar double_scalar() { return {"double", "_d", false}; }
Scalar float_scalar() { return {"float", "_f", true}; }

Names::Names(const lower::Module& module, const lower::Module* model)
    : module_(module), model_(model), prefix_(module.law.empty() ? module.model + "_" : module.model + "_" + module.law + "_") {}

const lower::Record* Names::record(const std::string& name) const {
    for (const lower::Record& r : module_.records)
        if (r.name == name) return &r;
    if (model_)
        for (const lower::Record& r : model_->records)
            if (r.name == name) return &r;
    return nullptr;
}

int Names::size(int size, const std::string& name) const {
    if (size > 0 || name.empty()) return size;
    for (const lower::Module* m : {&module_, model_})
        if (m)
            for (const lower::Constant& c : m->constants)
                if (c.name == name) return std::stoi(c.value);
    throw std::logic_error("c printer: no constant `" + name + "` gives a size");
}

std::string Names::size_text(int size, const std::string& name) const {
    if (name.empty()) return std::to_string(size);
    for (const lower::Constant& c : module_.constants)
        if (c.name == name) return constant_name(name);
    return model_prefix() + name;  // the model's constant (kStates)
}

std::string Names::index_name(const std::string& scope, const std::string& name) const {
    for (const lower::Enumeration& e : module_.enumerations)
        if (e.scope == scope) return prefix_ + scope + "_" + name;
    return model_prefix() + scope + "_" + name;
}

int Names::rows(const lower::Type& t) const { return size(t.rows, t.rows_name); }
int Names::cols(const lower::Type& t) const { return t.kind == lower::Type::Kind::matrix ? size(t.cols, t.cols_name) : 1; }

int Names::entries(const lower::Type& t) const {
    if (t.kind == lower::Type::Kind::vector) return rows(t);
    if (t.kind == lower::Type::Kind::matrix) return rows(t) * cols(t);
    return 1;
}

std::string Names::extent(const lower::Type& t) const {
    // C has no empty array: one unused entry, as ctrlgen::Vector<Scalar, 0> holds.
    if (entries(t) == 0) return "[1]";
    // A matrix's extent is a number: a product of two enumeration constants
    // mixes essential types (MISRA C:2012 rule 10.4).
    if (t.kind == lower::Type::Kind::matrix) return "[" + std::to_string(entries(t)) + "]";
    return "[" + size_text(t.rows, t.rows_name) + "]";
}

std::string Names::record_type(const std::string& name, const Scalar& s) const {
    const lower::Record* own = nullptr;
    for (const lower::Record& r : module_.records)
        if (r.name == name) own = &r;
    // A record this module does not declare is its model's (a law reads Params).
    const std::string prefix = own ? prefix_ : model_prefix();
    const bool scalar_dependent = own ? own->scalar_dependent : true;
    return prefix + name + (scalar_dependent ? s.suffix : "");
}

const lower::Constant* Names::constant(const std::string& name) const {
    for (const lower::Constant& c : module_.constants)
        if (c.name == name && c.scope.empty()) return &c;
    return nullptr;
}

std::string Names::function_name(const lower::Function& f, const Scalar& s) const {
    // A function of the model (outputs(), which a law's measure() calls) has the model's prefix.
    bool of_model = false;
    if (model_)
        for (const lower::Function& m : model_->functions) of_model = of_model || &m == &f;
    return (of_model ? model_prefix() : prefix_) + f.name + (f.variant == "coefficients" ? "_k" : "") + s.suffix;
}

const lower::Function* Names::function(const std::string& name, const std::string& variant) const {
    for (const lower::Function& f : module_.functions)
        if (f.name == name && f.variant == variant && !f.forwarding) return &f;
    for (const lower::Function& f : module_.functions)
        if (f.name == name && f.variant == variant) return &f;
    return nullptr;
}

std::vector<const lower::Function*> Names::printed() const {
    const Scalar any = double_scalar();
    std::map<std::string, const lower::Function*> kept;  // by C name
    for (const lower::Function& f : module_.functions) {
        const lower::Function*& k = kept[function_name(f, any)];
        const bool better = !k || (k->forwarding && !f.forwarding) ||
                            (k->forwarding == f.forwarding && f.arguments.size() > k->arguments.size());
        if (better) k = &f;
    }
    std::vector<const lower::Function*> out;
    for (const lower::Function& f : module_.functions)
        if (kept[function_name(f, any)] == &f) out.push_back(&f);
    return out;
}

bool Names::is_printed(const lower::Function& f) const {
    bool of_module = false;
    for (const lower::Function& m : module_.functions) of_module = of_module || &m == &f;
    if (!of_module) return true;  // the model's
    for (const lower::Function* p : printed())
        if (p == &f) return true;
    return false;
}

std::vector<const lower::Function*> Names::callable() const {
    std::vector<const lower::Function*> out;
    for (const lower::Function& f : module_.functions) out.push_back(&f);
    if (model_)
        for (const lower::Function& f : model_->functions) out.push_back(&f);
    return out;
}

std::string Names::value_type(const lower::Type& t, const Scalar& s) const {
    switch (t.kind) {
        case lower::Type::Kind::none: return "void";
        case lower::Type::Kind::scalar: return s.type;
        case lower::Type::Kind::boolean: return "bool";
        case lower::Type::Kind::integer: return "int";
        case lower::Type::Kind::mode: return mode_type();
        case lower::Type::Kind::record: return record_type(t.name, s);
        case lower::Type::Kind::vector:
        case lower::Type::Kind::matrix: return s.type;  // the entries' type; the caller adds the extent
    }
    throw std::logic_error("c printer: a type of no kind");
}

namespace {

// A decimal without a point or an exponent ("2") is an integer in C: give it
// a fractional part, so that it is a floating literal ("2.0").
std::string floating(std::string digits) {
    if (digits.find_first_of(".eEn") == std::string::npos) digits += ".0";
    return digits;
}

}  // namespace

std::string literal(const GiNaC::numeric& n, const Scalar& s) {
    const bool small_integer = n.is_integer() && GiNaC::abs(n) < GiNaC::numeric(1000000000000000LL);
    const double value = small_integer ? static_cast<double>(n.to_long()) : double_of(n);
    if (!s.is_float) return floating(fmt::format("{}", value));
    const float rounded = static_cast<float>(value);
    // Beyond float's range (a law whose float instantiation is refused):
    // the conversion spelled out, which -Werror=overflow refuses to compile.
    if (std::isinf(rounded) && !std::isinf(value)) return "(float)" + floating(fmt::format("{}", value));
    return floating(fmt::format("{}", rounded)) + "f";
}

}  // namespace ctrlgen::print::c
