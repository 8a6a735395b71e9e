#include "symbolic/numeric_form.hpp"

#include "symbolic/definition.hpp"

#include "symbolic/calculus.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace ctrlgen {

using namespace GiNaC;

namespace {

constexpr double unit_roundoff = 0x1p-53;
constexpr double infinity = std::numeric_limits<double>::infinity();
// The most arguments a function of the table takes (project's four).
constexpr size_t kMaxArity = 4;

// Sets GiNaC's working precision for a scope.
class DigitsGuard {
public:
    explicit DigitsGuard(int digits) : saved_(static_cast<long>(Digits)) { Digits = digits; }
    ~DigitsGuard() { Digits = saved_; }
    DigitsGuard(const DigitsGuard&) = delete;
    DigitsGuard& operator=(const DigitsGuard&) = delete;

private:
    long saved_;
};

double integer_power(double base, long exponent) {
    const bool invert = exponent < 0;
    unsigned long k = invert ? static_cast<unsigned long>(-exponent) : static_cast<unsigned long>(exponent);
    double result = 1, square = base;
    while (k) {
        if (k & 1) result *= square;
        square *= square;
        k >>= 1;
    }
    return invert ? 1 / result : result;
}

}  // namespace

NumericForm::NumericForm(const std::vector<ex>& expressions, const std::vector<ex>& variables)
    : variables_(variables) {
    for (size_t i = 0; i < variables.size(); ++i) {
        if (!is_a<symbol>(variables[i])) throw std::invalid_argument("a variable of a numeric form is not a symbol");
        Node n;
        n.op = Op::variable;
        n.first = static_cast<std::uint32_t>(i);
        seen_.emplace(variables[i], add_node(n, {}));
    }
    for (const ex& e : expressions) outputs_.push_back(compile(e));
    seen_.clear();
    seen_node_.clear();
    alive_.clear();
}

NumericForm::NumericForm(const std::vector<ex>& expressions) : NumericForm(expressions, symbols_of(expressions)) {}

std::uint32_t NumericForm::add_node(Node node, const std::vector<std::uint32_t>& operands) {
    node.first = node.op == Op::variable ? node.first : static_cast<std::uint32_t>(operands_.size());
    node.count = static_cast<std::uint32_t>(operands.size());
    operands_.insert(operands_.end(), operands.begin(), operands.end());
    nodes_.push_back(node);
    exact_.emplace_back();
    return static_cast<std::uint32_t>(nodes_.size() - 1);
}

std::uint32_t NumericForm::compile(const ex& e) {
    const basic* node = &ex_to<basic>(e);
    if (const auto it = seen_node_.find(node); it != seen_node_.end()) return it->second;
    const std::uint32_t index = compile_node(e);
    seen_node_.emplace(node, index);
    alive_.push_back(e);
    return index;
}

std::uint32_t NumericForm::compile_node(const ex& e) {
    if (const auto it = seen_.find(e); it != seen_.end()) return it->second;
    Node n;
    std::vector<std::uint32_t> operands;
    ex exact;
    if (is_exactly_a<numeric>(e)) {
        const numeric& c = ex_to<numeric>(e);
        if (!c.is_real()) throw std::invalid_argument("a numeric form has no complex numbers");
        n.op = Op::constant;
        n.value = double_of(c);
        exact = e;
    } else if (is_a<constant>(e)) {
        n.op = Op::named_constant;
        n.value = ex_to<numeric>(e.evalf()).to_double();
        exact = e;
    } else if (is_exactly_a<definition>(e)) {
        // A definition is its expression, compiled once for all its uses.
        const std::uint32_t index = compile(ex_to<definition>(e).expression());
        seen_.emplace(e, index);
        return index;
    } else if (is_a<symbol>(e)) {
        throw std::invalid_argument("the symbol " + ex_to<symbol>(e).get_name() + " is not a variable of the numeric form");
    } else if (is_a<add>(e) || is_a<mul>(e)) {
        n.op = is_a<add>(e) ? Op::add : Op::mul;
        for (size_t i = 0; i < e.nops(); ++i) operands.push_back(compile(e.op(i)));
    } else if (is_a<power>(e)) {
        const ex exponent = e.op(1);
        operands.push_back(compile(e.op(0)));
        if (exponent.info(info_flags::integer) && abs(ex_to<numeric>(exponent)) < numeric(1L << 30)) {
            n.op = Op::power_integer;
            n.exponent = ex_to<numeric>(exponent).to_long();
        } else {
            n.op = Op::power;
            operands.push_back(compile(exponent));
        }
    } else if (is_a<function>(e)) {
        const FunctionEntry* f = function_of(e);
        if (!f || e.nops() > kMaxArity)
            throw std::invalid_argument("a numeric form cannot evaluate " + ex_to<function>(e).get_name() + "()");
        n.op = Op::call;
        n.function = f;
        for (size_t i = 0; i < e.nops(); ++i) operands.push_back(compile(e.op(i)));
    } else {
        throw std::invalid_argument("a numeric form cannot evaluate this kind of expression");
    }
    const std::uint32_t index = add_node(n, operands);
    exact_[index] = exact;
    seen_.emplace(e, index);
    return index;
}

std::vector<double> NumericForm::evaluate(const std::vector<double>& point) const {
    if (point.size() != variables_.size()) throw std::invalid_argument("a point of the wrong dimension");
    std::vector<double> v(nodes_.size());
    for (size_t i = 0; i < nodes_.size(); ++i) {
        const Node& n = nodes_[i];
        const std::uint32_t* arg = operands_.data() + n.first;
        const auto a = [&](size_t k) { return v[arg[k]]; };
        switch (n.op) {
        case Op::constant:
        case Op::named_constant: v[i] = n.value; break;
        case Op::variable: v[i] = point[n.first]; break;
        case Op::add: {
            double s = 0;
            for (size_t k = 0; k < n.count; ++k) s += a(k);
            v[i] = s;
            break;
        }
        case Op::mul: {
            double p = 1;
            for (size_t k = 0; k < n.count; ++k) p *= a(k);
            v[i] = p;
            break;
        }
        case Op::power_integer: v[i] = integer_power(a(0), n.exponent); break;
        case Op::power: v[i] = std::pow(a(0), a(1)); break;
        case Op::call: {
            double args[kMaxArity];
            for (size_t k = 0; k < n.count; ++k) args[k] = a(k);
            v[i] = n.function->value(args);
            break;
        }
        }
    }
    std::vector<double> out;
    out.reserve(outputs_.size());
    for (std::uint32_t o : outputs_) out.push_back(v[o]);
    return out;
}

std::vector<NumericForm::Bounded> NumericForm::evaluate_bounded(const std::vector<double>& point,
                                                                 const std::vector<double>& input_errors) const {
    if (point.size() != variables_.size() || (!input_errors.empty() && input_errors.size() != point.size()))
        throw std::invalid_argument("a point of the wrong dimension");
    constexpr double u = unit_roundoff;
    std::vector<Bounded> v(nodes_.size());
    for (size_t i = 0; i < nodes_.size(); ++i) {
        const Node& n = nodes_[i];
        const std::uint32_t* arg = operands_.data() + n.first;
        const auto a = [&](size_t k) { return v[arg[k]].value; };
        const auto e = [&](size_t k) { return v[arg[k]].error; };
        double value = 0, error = 0;
        switch (n.op) {
        case Op::constant:
        case Op::named_constant:
            value = n.value;
            error = u * std::fabs(value);
            break;
        case Op::variable:
            value = point[n.first];
            error = input_errors.empty() ? 0 : input_errors[n.first];
            break;
        case Op::add: {
            double magnitude = 0;
            for (size_t k = 0; k < n.count; ++k) {
                value += a(k);
                error += e(k);
                magnitude += std::fabs(a(k));
            }
            error += static_cast<double>(n.count) * u * magnitude;
            break;
        }
        case Op::mul: {
            double exact = 1, widened = 1;
            value = 1;
            for (size_t k = 0; k < n.count; ++k) {
                value *= a(k);
                exact *= std::fabs(a(k));
                widened *= std::fabs(a(k)) + e(k);
            }
            error = (widened - exact) * (1 + 4 * u) + static_cast<double>(n.count) * u * exact;
            break;
        }
        case Op::power_integer: {
            const double base = std::fabs(a(0)), eb = e(0);
            value = integer_power(a(0), n.exponent);
            const double k = static_cast<double>(std::labs(n.exponent));
            if (n.exponent > 0)
                error = (integer_power(base + eb, n.exponent) - std::fabs(value)) * (1 + 4 * u);
            else
                error = eb >= base ? infinity : (integer_power(base - eb, n.exponent) - std::fabs(value)) * (1 + 4 * u);
            error += 2 * k * u * std::fabs(value);
            break;
        }
        case Op::power: {
            const double b = a(0), p = a(1);
            value = std::pow(b, p);
            if (!(e(0) < 0.5 * std::fabs(b))) {
                error = infinity;
                break;
            }
            error = std::fabs(p * value / b) * e(0) * 2 + std::fabs(std::log(std::fabs(b)) * value) * e(1) * 2 +
                    4 * u * std::fabs(value);
            break;
        }
        case Op::call: {
            double args[kMaxArity], errors[kMaxArity];
            for (size_t k = 0; k < n.count; ++k) args[k] = a(k), errors[k] = e(k);
            const Bounded b = n.function->bounded(args, errors);
            value = b.value;
            error = b.error;
            break;
        }
        }
        if (std::isnan(value)) error = infinity;
        v[i] = {value, error};
    }
    std::vector<Bounded> out;
    out.reserve(outputs_.size());
    for (std::uint32_t o : outputs_) out.push_back(v[o]);
    return out;
}

std::optional<std::vector<numeric>> NumericForm::evaluate_precise(const std::vector<numeric>& point, int digits) const {
    if (point.size() != variables_.size()) throw std::invalid_argument("a point of the wrong dimension");
    const DigitsGuard precision(digits);
    const numeric one(1);
    std::vector<numeric> v(nodes_.size());
    try {
        for (size_t i = 0; i < nodes_.size(); ++i) {
            const Node& n = nodes_[i];
            const std::uint32_t* arg = operands_.data() + n.first;
            const auto a = [&](size_t k) -> const numeric& { return v[arg[k]]; };
            numeric r;
            switch (n.op) {
            case Op::constant: r = ex_to<numeric>(exact_[i].evalf()); break;
            case Op::named_constant: r = ex_to<numeric>(exact_[i].evalf()); break;
            case Op::variable: r = ex_to<numeric>(ex(point[n.first]).evalf()); break;
            case Op::add:
                r = 0;
                for (size_t k = 0; k < n.count; ++k) r = r.add(a(k));
                break;
            case Op::mul:
                r = one;
                for (size_t k = 0; k < n.count; ++k) r = r.mul(a(k));
                break;
            case Op::power_integer:
                if (a(0).is_zero() && n.exponent < 0) return std::nullopt;
                r = a(0).power(numeric(n.exponent));
                break;
            case Op::power:
                if (a(0).is_zero()) return std::nullopt;
                r = a(0).power(a(1));
                break;
            case Op::call: {
                numeric args[kMaxArity];
                for (size_t k = 0; k < n.count; ++k) args[k] = a(k);
                const std::optional<numeric> value = n.function->precise(args);
                if (!value) return std::nullopt;
                r = *value;
                break;
            }
            }
            if (!r.is_real()) return std::nullopt;
            v[i] = r;
        }
    } catch (const std::exception&) {  // CLN's poles and overflows
        return std::nullopt;
    }
    std::vector<numeric> out;
    out.reserve(outputs_.size());
    for (std::uint32_t o : outputs_) out.push_back(v[o]);
    return out;
}

std::vector<double> point_values(const std::vector<ex>& variables, const lst& point) {
    std::vector<double> values;
    values.reserve(variables.size());
    for (const ex& v : variables) {
        bool found = false;
        for (const ex& relation : point)
            if (relation.lhs().is_equal(v)) {
                const ex number = relation.rhs().evalf();
                if (!is_a<numeric>(number) || !ex_to<numeric>(number).is_real())
                    throw std::runtime_error("a point is given as symbol == real number");
                values.push_back(double_of(ex_to<numeric>(number)));
                found = true;
                break;
            }
        if (!found) throw std::runtime_error("expression is not numeric after substitution: " + ex_to<symbol>(v).get_name() + " has no value");
    }
    return values;
}

namespace {

// Each expression is compiled once over its own symbols: the checks evaluate
// a few expressions at many points. Bounded, so that a long run does not keep
// every expression it ever evaluated. Keyed by the expression object (which
// the entry keeps alive, so its address is not reused): the checks pass the
// same objects again, and comparing equal trees node by node would cost what
// compiling does.
const NumericForm& compiled_form(const ex& e) {
    struct Compiled {
        ex expression;
        NumericForm form;
    };
    static std::unordered_map<const basic*, Compiled> cache;
    auto it = cache.find(&ex_to<basic>(e));
    if (it == cache.end()) {
        if (cache.size() >= 4096) cache.clear();
        try {
            it = cache.emplace(&ex_to<basic>(e), Compiled{e, NumericForm({e})}).first;
        } catch (const std::invalid_argument& error) {
            throw std::runtime_error(std::string("expression is not numeric after substitution: ") + error.what());
        }
    }
    return it->second.form;
}

}  // namespace

double value_at(const ex& e, const lst& point) {
    const NumericForm& form = compiled_form(e);
    const double value = form.evaluate(point_values(form.variables(), point))[0];
    if (std::isnan(value)) throw UndefinedValue("expression has no real value at this point");
    if (std::isinf(value)) throw UndefinedValue("division by zero at this point");
    return value;
}

NumericForm::Bounded bounded_value_at(const ex& e, const lst& point, const exmap& errors) {
    const NumericForm& form = compiled_form(e);
    const std::vector<double> values = point_values(form.variables(), point);
    std::vector<double> input_errors;
    for (size_t i = 0; i < values.size(); ++i) {
        const ex& v = form.variables()[i];
        const auto given = errors.find(v);
        double error = given == errors.end() ? 0 : given->second.is_zero() ? 0 : double_of(ex_to<numeric>(given->second));
        // A rational double does not hold (1/10) is rounded: half an ulp.
        for (const ex& relation : point)
            if (relation.lhs().is_equal(v)) {
                const ex number = relation.rhs();
                if (is_a<numeric>(number) && ex_to<numeric>(number).is_rational() &&
                    exact_rational(values[i]) != ex_to<numeric>(number))
                    error += unit_roundoff * std::fabs(values[i]);
                break;
            }
        input_errors.push_back(error);
    }
    return form.evaluate_bounded(values, input_errors)[0];
}

}  // namespace ctrlgen
