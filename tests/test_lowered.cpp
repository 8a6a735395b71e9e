// The lowered program (generator/lower/) against the Law and the Model it was
// lowered from, without compiling any C++: for every spec of specs/ and every
// law, evaluate(), control() and controller_rates(), plain and with
// coefficients, and measure(), run by the interpreter (generator/lower/interpreter.hpp),
// equal GiNaC's evaluate(law, point) at random points (inputs, mode, the
// Output's signals, the states' rates), in double (relative error <= 1e-10:
// a law chains up to a hundred signals, and GiNaC sums in its own order)
// and float (<= 1e-3: at points far from a bearing's operating region the
// 4-DOF voltage law loses 1.7e-4 to float's rounding; a few points may round
// to another mode); and the
// model's drift, input_matrix, rate, outputs, state_jacobian and
// output_jacobian equal GiNaC's values of f, g, the rate, h and their
// Jacobians (double <= 1e-12, float <= 1e-4).
#include "analysis/lie.hpp"
#include "lower/interpreter.hpp"
#include "lower/lower.hpp"  // lower_model(), lower_law()
#include "support.hpp"
#include "symbolic/numeric_form.hpp"
#include "synthesis/law.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::lower::Interpreter;
template <typename Scalar>
using Val = ctrlgen::lower::Value<Scalar>;
using ctrlgen::test::close;
using ctrlgen::test::compiled;

namespace {

std::vector<std::string> spec_names() {
    std::vector<std::string> names;
    for (const auto& entry : std::filesystem::directory_iterator(std::string(CTRLGEN_SOURCE_DIR) + "/specs"))
        if (entry.path().extension() == ".toml") names.push_back(entry.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
}

// A value of magnitude 10^-e, e uniform in [0, 6], of either sign: states of
// every scale the specs use (gaps of 1e-4 m, currents of amperes), around
// the spec's operating point where it gives one.
double any_scale(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> exponent(0.0, 6.0), unit(-1.0, 1.0);
    return unit(rng) * std::pow(10.0, -exponent(rng));
}

std::vector<double> random_state(const Model& m, std::mt19937_64& rng) {
    std::vector<double> x(m.states.size(), 0.0);
    for (const auto& [i, v] : m.operating_point.states) x[i] = v;
    for (double& v : x) v += any_scale(rng) * std::max(1.0, std::abs(v));
    return x;
}

// v as Scalar holds it: the point GiNaC evaluates at is the one the program
// is given (near a pole 1/(X0 - x), rounding x to float alone changes the
// value in its fourth digit).
template <typename Scalar>
double held(double v) {
    return static_cast<double>(static_cast<Scalar>(v));
}

template <typename Scalar>
Val<Scalar> vector_of(const std::vector<double>& v) {
    std::vector<Scalar> s;
    for (double x : v) s.push_back(static_cast<Scalar>(x));
    return Val<Scalar>::vector(std::move(s));
}

template <typename Scalar>
std::vector<double> doubles(const Val<Scalar>& v) {
    if (v.kind == lower::Type::Kind::scalar) return {static_cast<double>(v.number)};
    std::vector<double> out;
    for (Scalar x : v.numbers) out.push_back(static_cast<double>(x));
    return out;
}

// The model's Params: every parameter that is not folded, at its value.
template <typename Scalar>
Val<Scalar> params_of(const Model& m) {
    Val<Scalar> p = Val<Scalar>::record_of("Params");
    for (const Parameter& q : m.parameters)
        if (!q.fold) p.set(q.name, Val<Scalar>::scalar(static_cast<Scalar>(q.value)));
    return p;
}

// Each entry of `got` against `want`, relative to its value with a floor of
// 1 % of the entry's largest magnitude over the points (where a result
// cancels terms of that size, its rounding error is theirs).
class Comparison {
public:
    Comparison(std::string what, double tolerance) : what_(std::move(what)), tolerance_(tolerance) {}
    void compare(const std::vector<double>& got, const std::vector<double>& want, const std::string& where) {
        ASSERT_EQ(got.size(), want.size()) << what_ << " " << where;
        if (scale_.size() < want.size()) scale_.resize(want.size(), 0.0);
        for (size_t i = 0; i < got.size(); ++i) {
            seen_.push_back({i, got[i], want[i], where});
            scale_[i] = std::max(scale_[i], std::abs(want[i]));
        }
    }
    int failures() const {
        int failures = 0;
        for (const Seen& s : seen_) {
            const auto verdict = close(s.got, s.want, tolerance_, std::max(1e-300, 0.01 * scale_[s.index]));
            if (!verdict && failures++ < 3) ADD_FAILURE() << what_ << "[" << s.index << "] at " << s.where << ": " << verdict.message();
        }
        return failures;
    }
    size_t compared() const { return seen_.size(); }

private:
    struct Seen {
        size_t index;
        double got, want;
        std::string where;
    };
    std::string what_;
    double tolerance_;
    std::vector<Seen> seen_;
    std::vector<double> scale_;
};

// ---------------------------------------------------------------- the model

std::vector<ex> entries(const matrix& M) {
    std::vector<ex> out;
    for (unsigned i = 0; i < M.rows(); ++i)
        for (unsigned j = 0; j < M.cols(); ++j) out.push_back(M(i, j));
    return out;
}

// Each function of the lowered model with the GiNaC expressions it computes.
struct ModelFunction {
    std::string name;
    std::vector<ex> expressions;
};

std::vector<ModelFunction> model_functions(const Model& m) {
    const lst x = m.state_symbols();
    matrix rates(static_cast<unsigned>(m.states.size()), 1), h(static_cast<unsigned>(m.outputs.size()), 1);
    for (unsigned i = 0; i < m.states.size(); ++i) rates(i, 0) = m.rate(i, 0);
    for (unsigned k = 0; k < m.outputs.size(); ++k) h(k, 0) = m.outputs[k].expr;
    return {{"drift", entries(m.f)},
            {"input_matrix", entries(m.g)},
            {"rate", entries(m.rate)},
            {"outputs", entries(h)},
            {"state_jacobian", entries(jacobian(rates, x))},
            {"output_jacobian", entries(jacobian(h, x))}};
}

template <typename Scalar>
void check_model(const Model& m, const lower::Module& module, double tolerance) {
    const Interpreter<Scalar> program(module);
    std::vector<ex> variables;
    for (const State& s : m.states) variables.push_back(s.symbol);
    for (const Variable& u : m.inputs) variables.push_back(u.symbol);
    for (const Variable& d : m.disturbances) variables.push_back(d.symbol);
    for (const Parameter& q : m.parameters) variables.push_back(q.symbol);
    std::mt19937_64 rng(20261224);
    for (const ModelFunction& f : model_functions(m)) {
        const NumericForm ginac(f.expressions, variables);
        Comparison comparison(m.name + " " + f.name, tolerance);
        for (int k = 0; k < 40; ++k) {
            std::vector<double> x = random_state(m, rng), u, d;
            for (double& v : x) v = held<Scalar>(v);
            for (size_t j = 0; j < m.inputs.size(); ++j) u.push_back(held<Scalar>(any_scale(rng)));
            for (size_t j = 0; j < m.disturbances.size(); ++j) d.push_back(held<Scalar>(any_scale(rng)));
            std::vector<double> point = x;
            point.insert(point.end(), u.begin(), u.end());
            point.insert(point.end(), d.begin(), d.end());
            // Params in float holds float(value); a folded one is in literals that are exact until printed.
            for (const Parameter& q : m.parameters) point.push_back(q.fold ? q.value : held<Scalar>(q.value));
            const std::vector<double> want = ginac.evaluate(point);
            if (!std::all_of(want.begin(), want.end(), [](double v) { return std::isfinite(v); })) continue;
            typename Interpreter<Scalar>::Bindings arguments{{"p", params_of<Scalar>(m)}, {"x", vector_of<Scalar>(x)}};
            const lower::Function& function = program.function(f.name);
            for (const lower::Argument& a : function.arguments) {
                if (a.name == "u") arguments["u"] = vector_of<Scalar>(u);
                if (a.name == "d") arguments["d"] = vector_of<Scalar>(d);
            }
            comparison.compare(doubles(program.run(function, arguments).result), want, "point " + std::to_string(k));
        }
        EXPECT_EQ(comparison.failures(), 0) << m.name << " " << f.name;
        EXPECT_GT(comparison.compared(), 0u) << m.name << " " << f.name << ": no point where GiNaC's values are finite";
    }
}

// ---------------------------------------------------------------- the laws

// A point of a law: the model's parameters, the measurements, the law's
// parameters at their defaults, its states, the references and the previous mode.
struct LawPoint {
    std::vector<double> measurements, states;
    std::vector<std::vector<double>> references;
    size_t previous_mode = 0;
    lst substitution;
};

// The model's parameters as Params<Scalar> holds them (a folded one is in
// literals, exact until printed).
template <typename Scalar>
lst held_parameters(const Model& m) {
    lst values;
    for (const Parameter& q : m.parameters) values.append(q.symbol == numeric_of(q.fold ? q.value : held<Scalar>(q.value)));
    return values;
}

// Every value as Scalar holds it, so that GiNaC evaluates at the point the program is given.
template <typename Scalar>
std::optional<LawPoint> random_law_point(const Model& m, const Law& law, std::mt19937_64& rng) {
    LawPoint p;
    const std::vector<double> x = random_state(m, rng);
    lst at_state = m.parameter_values();
    for (size_t i = 0; i < m.states.size(); ++i) at_state.append(m.states[i].symbol == x[i]);
    p.substitution = held_parameters<Scalar>(m);
    for (const Variable& y : law.measurements) {
        double value = 0;
        if (!law.reads_outputs) {
            value = x[static_cast<size_t>(m.state_index(y.symbol))];
        } else {
            for (const Output& o : m.outputs)
                if (o.name == y.name) value = to_double(o.expr, at_state);
        }
        if (!std::isfinite(value)) return std::nullopt;
        p.measurements.push_back(held<Scalar>(value));
        p.substitution.append(y.symbol == numeric_of(p.measurements.back()));
    }
    for (const LawParameter& q : law.parameters) p.substitution.append(q.symbol == numeric_of(held<Scalar>(q.value)));
    for (const ControllerState& z : law.states) {
        p.states.push_back(held<Scalar>(z.initial != 0 ? z.initial * (1 + 0.2 * any_scale(rng)) : any_scale(rng)));
        p.substitution.append(z.symbol == numeric_of(p.states.back()));
    }
    for (const Reference& r : law.references) {
        p.references.emplace_back();
        for (const realsymbol& d : r.derivatives) {
            p.references.back().push_back(held<Scalar>(0.1 * any_scale(rng)));
            p.substitution.append(d == numeric_of(p.references.back().back()));
        }
    }
    if (law.remembers_mode) {
        p.previous_mode = static_cast<size_t>(rng() % law.modes.size());
        p.substitution.append(law.previous_mode == static_cast<int>(p.previous_mode));
    }
    return p;
}

// The arguments of a law's function by their types and names: Params,
// Gains (the law's parameters at their defaults), Coefficients (the module's
// coefficients() of those), the measurements, u (the inputs applied) and z
// (the states) of controller_rates(), Memory (the states and the previous
// mode), Reference (a vector per tracked output).
template <typename Scalar>
class LawArguments {
public:
    LawArguments(const Interpreter<Scalar>& program, const Model& m, const Law& law) : program_(program), law_(law) {
        params_ = params_of<Scalar>(m);
        gains_ = Val<Scalar>::record_of("Gains");
        for (const LawParameter& q : law.parameters) gains_.set(q.name, Val<Scalar>::scalar(static_cast<Scalar>(q.value)));
    }

    typename Interpreter<Scalar>::Bindings of(const lower::Function& f, const LawPoint& p, const std::vector<double>& u = {}) {
        typename Interpreter<Scalar>::Bindings bound;
        for (const lower::Argument& a : f.arguments) {
            if (a.name.empty()) continue;  // not read
            bound[a.name] = value(f, a, p, u);
        }
        return bound;
    }

private:
    Val<Scalar> value(const lower::Function& f, const lower::Argument& a, const LawPoint& p, const std::vector<double>& u) {
        const lower::Type& t = a.type;
        if (t.kind == lower::Type::Kind::vector) {
            if (a.name == "u") return vector_of<Scalar>(u);
            if (a.name == "z") return vector_of<Scalar>(p.states);
            return vector_of<Scalar>(p.measurements);
        }
        if (t.kind == lower::Type::Kind::record && t.name == "Params") return params_;
        if (t.kind == lower::Type::Kind::record && t.name == "Gains") return gains_;
        if (t.kind == lower::Type::Kind::record && t.name == "Coefficients")
            return program_.run("coefficients", {{"p", params_}, {"c", gains_}}).result;
        if (t.kind == lower::Type::Kind::record && t.name == "Memory") {
            Val<Scalar> memory = program_.defaults("Memory");
            for (size_t i = 0; i < law_.states.size(); ++i)
                memory.set(law_.states[i].name, Val<Scalar>::scalar(static_cast<Scalar>(p.states[i])));
            if (law_.remembers_mode) memory.set("mode", Val<Scalar>::mode(program_.mode_index(law_.modes[p.previous_mode].name)));
            return memory;
        }
        if (t.kind == lower::Type::Kind::record && t.name == "Reference") {
            Val<Scalar> reference = Val<Scalar>::record_of("Reference");
            for (size_t i = 0; i < law_.references.size(); ++i)
                reference.set(law_.references[i].output, vector_of<Scalar>(p.references[i]));
            return reference;
        }
        ADD_FAILURE() << law_.name << ": " << f.name << "'s argument `" << a.name << "` of a type the test does not bind";
        return Val<Scalar>::none();
    }

    const Interpreter<Scalar>& program_;
    const Law& law_;
    Val<Scalar> params_, gains_;
};

// What one law's functions are compared by: each variant's evaluate() and
// control() (inputs, mode, signals) and controller_rates().
struct LawComparisons {
    LawComparisons(const std::string& what, double tolerance)
        : inputs(what + " evaluate() u", tolerance), control(what + " control() u", tolerance),
          signals(what + " signals", tolerance), rates(what + " controller_rates()", tolerance) {}
    Comparison inputs, control, signals, rates;
    int other_mode = 0;
};

template <typename Scalar>
bool has(const Interpreter<Scalar>& program, const std::string& function) {
    for (const lower::Function& f : program.module().functions)
        if (f.name == function) return true;
    return false;
}

// One point: GiNaC's value against every variant's functions.
template <typename Scalar>
void compare_at(const Interpreter<Scalar>& program, LawArguments<Scalar>& arguments, const Law& law, const LawPoint& p,
                const LawValue& want, const std::string& where, bool exact_modes, LawComparisons& c) {
    const std::string mode = law.modes[want.mode].name + (want.saturated ? "_saturated" : "");
    for (const std::string variant : {"", "coefficients"}) {
        if (variant == "coefficients" && !has(program, "coefficients")) continue;
        const lower::Function& evaluate_f = program.function("evaluate", variant);
        const Val<Scalar> out = program.run(evaluate_f, arguments.of(evaluate_f, p)).result;
        const std::string got_mode = program.mode_name(out.at("mode").whole);
        if (got_mode != mode) {
            if (c.other_mode++ < 3 && exact_modes) ADD_FAILURE() << "mode " << got_mode << " at " << where << " " << variant;
            return;
        }
        c.inputs.compare(doubles(out.at("u")), want.outputs, where + " " + variant);
        std::vector<double> got_signals, want_signals;
        for (size_t k = 0; k < law.signals.size(); ++k)
            if (law.signals[k].in_output) {
                got_signals.push_back(doubles(out.at(law.signals[k].name))[0]);
                want_signals.push_back(want.signals[k]);
            }
        c.signals.compare(got_signals, want_signals, where + " " + variant);
        const lower::Function& control_f = program.function("control", variant);
        const Val<Scalar> control = program.run(control_f, arguments.of(control_f, p)).result;
        EXPECT_EQ(program.mode_name(control.at("mode").whole), got_mode) << "control() at " << where << " " << variant;
        c.control.compare(doubles(control.at("u")), want.outputs, where + " " + variant);
        if (law.states.empty()) continue;
        std::vector<double> applied;
        for (double u : want.outputs) applied.push_back(held<Scalar>(u));
        const lower::Function& rates_f = program.function("controller_rates", variant);
        c.rates.compare(doubles(program.run(rates_f, arguments.of(rates_f, p, applied)).result), want.state_rates,
                        where + " " + variant);
    }
}

// A law's functions against GiNaC's evaluate(law, point) at 30 points where GiNaC's inputs are finite.
template <typename Scalar>
void check_law(const Model& m, const Law& law, const lower::Module& model_module, const lower::Module& module,
               double tolerance, bool exact_modes) {
    const Interpreter<Scalar> program(module, &model_module);
    LawArguments<Scalar> arguments(program, m, law);
    const std::string what = m.name + "/" + law.name;
    LawComparisons c(what, tolerance);
    int points = 0;
    std::mt19937_64 rng(7);
    for (int attempt = 0; attempt < 400 && points < 30; ++attempt) {
        const std::optional<LawPoint> p = random_law_point<Scalar>(m, law, rng);
        if (!p) continue;
        LawValue want;
        try {
            want = evaluate(law, p->substitution);
        } catch (const std::exception&) {
            continue;  // outside the law's domain (a division by an exact 0)
        }
        if (!std::all_of(want.outputs.begin(), want.outputs.end(), [](double v) { return std::isfinite(v); })) continue;
        ++points;
        compare_at(program, arguments, law, *p, want, what + " point " + std::to_string(attempt), exact_modes, c);
    }
    EXPECT_GE(points, 10) << what << ": too few points where GiNaC's law is finite";
    if (exact_modes) EXPECT_EQ(c.other_mode, 0) << what;
    EXPECT_LE(c.other_mode, std::max(1, points / 50)) << what << ": float picks another mode too often";
    for (const Comparison* k : {&c.inputs, &c.control, &c.signals, &c.rates}) EXPECT_EQ(k->failures(), 0) << what;
}

// measure(p, x): the states a law reads, or the outputs h(x) it measures
// (through the model's outputs()), against GiNaC's values of them.
template <typename Scalar>
void check_measure(const Model& m, const Law& law, const lower::Module& model_module, const lower::Module& module,
                   double tolerance) {
    const Interpreter<Scalar> program(module, &model_module);
    std::vector<ex> measured;
    for (const Variable& y : law.measurements) {
        measured.push_back(y.symbol);
        if (law.reads_outputs)
            for (const Output& o : m.outputs)
                if (o.name == y.name) measured.back() = o.expr;
    }
    Comparison comparison(m.name + "/" + law.name + " measure()", tolerance);
    std::mt19937_64 rng(5);
    for (int k = 0; k < 10; ++k) {
        std::vector<double> x = random_state(m, rng);
        for (double& v : x) v = held<Scalar>(v);
        lst at = held_parameters<Scalar>(m);
        for (size_t i = 0; i < m.states.size(); ++i) at.append(m.states[i].symbol == numeric_of(x[i]));
        std::vector<double> want;
        for (const ex& e : measured) want.push_back(to_double(e, at));
        const auto run = program.run("measure", {{"p", params_of<Scalar>(m)}, {"x", vector_of<Scalar>(x)}});
        comparison.compare(doubles(run.result), want, "state " + std::to_string(k));
    }
    EXPECT_EQ(comparison.failures(), 0) << m.name << "/" << law.name;
}

template <typename Scalar>
void check_every_spec(double model_tolerance, double tolerance, bool exact_modes) {
    int laws = 0;
    for (const std::string& spec : spec_names()) {
        const Compiled& c = compiled(spec);
        const lower::Module model = lower::lower_model(c.model);
        check_model<Scalar>(c.model, model, model_tolerance);
        for (const Law& law : c.laws) {
            const lower::Module module = lower::lower_law(c.model, printed_law(c.model, law));  // as generated
            check_law<Scalar>(c.model, law, model, module, tolerance, exact_modes);
            check_measure<Scalar>(c.model, law, model, module, model_tolerance);
            ++laws;
        }
    }
    EXPECT_GE(laws, 25);
}

}  // namespace

TEST(Lowered, EveryLawAndModelEqualsGinacInDouble) { check_every_spec<double>(1e-12, 1e-10, true); }
TEST(Lowered, EveryLawAndModelEqualsGinacInFloat) { check_every_spec<float>(1e-4, 1e-3, false); }

