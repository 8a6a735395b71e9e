#include "print/c_names.hpp"

#include "symbolic/calculus.hpp"

#include <fmt/format.h>

#include <cmath>
#include <map>
#include <stdexcept>

namespace ctrlgen::print::c {

Scalar double_scalar() { return {"double", "_d", false}; }
Scalar float_scalar() { return {"float", "_f", true}; }

Names::Names(const lower::Module& module, const lower::Module* model, std::vector<const lower::Module*> used)
    : module_(module), model_(model), used_(std::move(used)),
      prefix_(module.law.empty() ? module.model + "_" : module.model + "_" + module.law + "_") {}

const lower::Module& Names::used(const std::string& name) const {
    for (const lower::Module* m : used_)
        if (m->law == name) return *m;
    throw std::logic_error("c printer: " + prefix_ + " refers to the module `" + name + "`, which it was not given");
}

std::string Names::prefix_of(const std::string& of) const { return of.empty() ? prefix_ : module_.model + "_" + of + "_"; }

const lower::Record* Names::record(const std::string& name, const std::string& of) const {
    if (!of.empty()) {
        for (const lower::Record& r : used(of).records)
            if (r.name == name) return &r;
        return nullptr;
    }
    for (const lower::Record& r : module_.records)
        if (r.name == name) return &r;
    if (model_)
        for (const lower::Record& r : model_->records)
            if (r.name == name) return &r;
    return nullptr;
}

int Names::size(int size, const std::string& name, const std::string& of) const {
    if (size > 0 || name.empty()) return size;
    for (const lower::Module* m : {of.empty() ? &module_ : &used(of), of.empty() ? model_ : nullptr})
        if (m)
            for (const lower::Constant& c : m->constants)
                if (c.name == name) return std::stoi(c.value);
    throw std::logic_error("c printer: no constant `" + name + "` gives a size");
}

std::string Names::size_text(int size, const std::string& name, const std::string& of) const {
    if (name.empty()) return std::to_string(size);
    if (!of.empty()) return prefix_of(of) + name;  // the used module's constant (ekf's kMeasurements)
    for (const lower::Constant& c : module_.constants)
        if (c.name == name) return constant_name(name);
    return model_prefix() + name;  // the model's constant (kStates)
}

std::string Names::index_name(const std::string& scope, const std::string& name) const {
    for (const lower::Enumeration& e : module_.enumerations)
        if (e.scope == scope) return prefix_ + scope + "_" + name;
    return model_prefix() + scope + "_" + name;
}

int Names::rows(const lower::Type& t) const { return size(t.rows, t.rows_name, t.module); }
int Names::cols(const lower::Type& t) const {
    return t.kind == lower::Type::Kind::matrix ? size(t.cols, t.cols_name, t.module) : 1;
}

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
    return "[" + size_text(t.rows, t.rows_name, t.module) + "]";
}

std::string Names::record_type(const std::string& name, const Scalar& s, const std::string& of) const {
    const lower::Record* own = nullptr;
    for (const lower::Record& r : of.empty() ? module_.records : used(of).records)
        if (r.name == name) own = &r;
    // A record this module does not declare is its model's (a law reads Params).
    const std::string prefix = own ? prefix_of(of) : model_prefix();
    const bool scalar_dependent = own ? own->scalar_dependent : true;
    return prefix + name + (scalar_dependent ? s.suffix : "");
}

const lower::Constant* Names::constant(const std::string& name) const {
    for (const lower::Constant& c : module_.constants)
        if (c.name == name && c.scope.empty()) return &c;
    return nullptr;
}

std::string Names::function_name(const lower::Function& f, const Scalar& s) const {
    // A function of the model (outputs(), which a law's measure() calls) has the model's prefix, one of a
    // used module (the observer's update()) that module's.
    std::string prefix = prefix_;
    if (model_)
        for (const lower::Function& m : model_->functions)
            if (&m == &f) prefix = model_prefix();
    for (const lower::Module* used : used_)
        for (const lower::Function& m : used->functions)
            if (&m == &f) prefix = prefix_of(used->law);
    // A variant in the name, `coefficients` spelled `k`: evaluate_k, step_loop, step_loop_k.
    std::string variant = f.variant;
    if (const size_t at = variant.find("coefficients"); at != std::string::npos) variant.replace(at, 12, "k");
    return prefix + f.name + (variant.empty() ? "" : "_" + variant) + s.suffix;
}

const lower::Function* Names::function(const std::string& name, const std::string& variant) const {
    for (const lower::Function& f : module_.functions)
        if (f.name == name && f.variant == variant && !f.forwarding) return &f;
    for (const lower::Function& f : module_.functions)
        if (f.name == name && f.variant == variant) return &f;
    return nullptr;
}

const lower::Record* Names::field_record(const lower::Field& f) const {
    return f.type.kind == lower::Type::Kind::record ? record(f.type.name, f.type.module) : nullptr;
}

bool Names::has_defaults(const lower::Record& r) const {
    for (const lower::Field& f : r.fields) {
        if (f.initial) return true;
        if (const lower::Record* inner = field_record(f); inner && inner != &r && has_defaults(*inner)) return true;
    }
    return false;
}

std::string Names::defaults_function(const lower::Record& r, const Scalar& s, const std::string& of) const {
    return prefix_of(of) + r.name + "_defaults" + (r.scalar_dependent ? s.suffix : "");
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

std::vector<const lower::Function*> Names::callable(const std::string& of) const {
    std::vector<const lower::Function*> out;
    if (!of.empty()) {
        for (const lower::Function& f : used(of).functions) out.push_back(&f);
        return out;
    }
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
        case lower::Type::Kind::record: return record_type(t.name, s, t.module);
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
