// The `high_gain` observer: derived in the observability normal form
// z = Phi(x) (analysis/observability.hpp), run in the model's coordinates.
//
//   x^' = f(x^) + g(x^) u + [dPhi/dx(x^)]^-1 L(epsilon) (y - h(x^)),
//
// equivalent to z^' = A z^ + B phi + (input terms) + L (y - z^_1) per chain:
// the error obeys the chain's e' = (A - L C) e plus the nonlinearity's
// difference, which L_j = alpha_j / epsilon^j dominates as epsilon shrinks
// (the error poles are the spec's poles over epsilon). Several measurements:
// one chain per measurement, of its observability index, L block diagonal.
//
// - dPhi/dx is inverted symbolically (adjugate over the cofactor determinant,
//   analysis/decoupling.hpp: no GiNaC inverse(), whose normal() picks signs by
//   hash order). Where it is singular (the normal form's singular set) every
//   denominator factor F of an entry that may vanish is regularised,
//   1/F -> F/(F^2 + delta^2) (`regularization` = delta, in F's units): equal
//   to 1/F within delta^2/F^2 away from the set, at most 1/(2 delta), 0 on it.
//   On the set the correction along the direction the measurement does not
//   see fades out, and the estimate follows the model's rate with the known
//   input there.
// - Peaking: the estimate starts in the model's region (each [[state]]'s
//   `range`) and every step is projected onto it (project_step: a step that
//   would leave the range stops at its bound), both Heun stages; with the
//   true state inside the region the projection never moves the estimate
//   away from it, and f(x^), dPhi/dx(x^) are only evaluated inside.
// - Discretisation: Heun's step of the observer's ODE over the period dt with
//   u held (the input applied over it); the first stage reads the previous
//   measurement (kept in Memory as `<output>_previous`, which starts at the
//   output of the initial estimate, so that the first innovation is 0) and
//   the second the new one: the trapezoid in y, second order like Heun's
//   step (y held at the new measurement in both stages would lead the
//   estimate by half a period). Heun is stable for the error dynamics when
//   dt |p| / epsilon < 2 for each real pole p (the report says it).
#include "synthesis/observer_methods.hpp"

#include "analysis/decoupling.hpp"
#include "analysis/lie.hpp"
#include "analysis/observability.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/double_range.hpp"
#include "symbolic/factor_set.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Names the observer adds, none a name of the model or taken twice.
class Names {
public:
    explicit Names(const Model& model) {
        for (const State& s : model.states) taken_.insert(s.name);
        for (const auto* list : {&model.inputs, &model.disturbances})
            for (const Variable& v : *list) taken_.insert(v.name);
        for (const Parameter& p : model.parameters) taken_.insert(p.name);
        for (const Definition& d : model.definitions) taken_.insert(d.name);
        for (const Definition& d : model.intermediates) taken_.insert(d.name);
        for (const Output& y : model.outputs) taken_.insert(y.name);  // the measurements' symbols
        taken_.insert("dt");
    }
    std::string operator()(const std::string& base) {
        std::string name = base;
        while (taken_.count(name)) name += "_";
        taken_.insert(name);
        return name;
    }

private:
    std::set<std::string> taken_;
};

// The gains per chain: alpha_1..alpha_k (L_j = alpha_j / epsilon^j) from
// `alpha` or `poles` (one row per measurement; one measurement may give a
// flat array), Hurwitz-checked.
std::vector<std::vector<double>> chain_gains(const ControllerKeys& keys, const Observer& o, const std::vector<int>& indices,
                                             const std::vector<std::string>& names, std::vector<double>& largest_pole) {
    const Value* poles = keys.get("poles");
    const Value* alpha = keys.get("alpha");
    if ((poles != nullptr) == (alpha != nullptr))
        keys.fail("give one of `poles` (the error poles at epsilon = 1, per measurement one per row of its chain) or `alpha`");
    const Value& given = poles ? *poles : *alpha;
    const std::string key = poles ? "poles" : "alpha";
    Value rows = given;
    const bool flat = given.kind == Value::Kind::array && !given.items.empty() &&
                      std::all_of(given.items.begin(), given.items.end(), [](const Value& v) { return v.kind == Value::Kind::number; });
    if (flat && o.measured.size() == 1) rows.items = {given};
    std::vector<std::vector<double>> gains;
    if (poles) {
        for (const auto& row : keys.pole_rows(rows, key)) {
            std::vector<double> c = characteristic_coefficients(row);  // constant term first
            std::reverse(c.begin(), c.end());
            gains.push_back(c);
            double largest = 0;
            for (const auto& p : row) largest = std::max(largest, std::abs(p));
            largest_pole.push_back(largest);
        }
    } else {
        gains = keys.number_rows(rows, key);
    }
    if (gains.size() != indices.size())
        keys.fail(given, key, fmt::format("needs one row per measurement ({}), not {}", o.measured.size(), gains.size()));
    for (size_t i = 0; i < gains.size(); ++i) {
        if (gains[i].size() != static_cast<size_t>(indices[i]))
            keys.fail(given, key, fmt::format("measurement `{}` has observability index {}: its row needs {} entries, not {}",
                                              names[i], indices[i], indices[i], gains[i].size()));
        std::vector<double> constant_first(gains[i].rbegin(), gains[i].rend());
        if (!routh_hurwitz(constant_first).hurwitz)
            keys.fail(given, key, "the gains of measurement `" + names[i] + "` do not make s^k + alpha_1 s^(k-1) + ... + alpha_k Hurwitz");
    }
    if (!poles)
        for (const auto& row : gains) {
            double largest = 0;
            for (const auto& p : characteristic_roots(std::vector<double>(row.rbegin(), row.rend()))) largest = std::max(largest, std::abs(p));
            largest_pole.push_back(largest);
        }
    return gains;
}

// An entry of dPhi/dx^-1 with every denominator factor that may vanish
// regularised as 1/F -> F/(F^2 + delta^2); unchanged where none may.
ex regularised_entry(const ex& entry, const ex& delta, const Model& model, bool& regularised) {
    const Factorization f = factorize(entry);
    ex out = f.constant;
    const lst x = model.state_symbols();
    for (const auto& [factor, power] : f.factors) {
        if (power < 0 && depends_on(factor, x) && !zero_set(factor, x, model.parameter_values()).factors.empty()) {
            out *= pow(factor / (simplify_nonsmooth(factor * factor) + delta * delta), -power);
            regularised = true;
        } else {
            out *= pow(factor, power);
        }
    }
    return simplify_nonsmooth(out);
}

struct Design {
    Observability observability;
    std::vector<ex> gains;         // L per normal-form row: alpha_j / epsilon^j signals
    std::vector<size_t> row_output;
    matrix inverse;                // dPhi/dx^-1, regularised, in the model's states
    std::vector<std::pair<double, double>> region;
};

// The rate of the observer at the estimate `at` (the model's states replaced
// by it), as signals `<prefix>_...`: the innovations, then per state
// f + g u + dPhi/dx^-1 L e.
std::vector<ex> observer_rate(Observer& o, const Model& model, const Design& d, const std::vector<ex>& at,
                              const std::vector<ex>& measurements, const std::string& stage, Names& names,
                              std::vector<ex>& innovation) {
    exmap to_estimate;
    for (size_t i = 0; i < model.states.size(); ++i) to_estimate[model.states[i].symbol] = at[i];
    innovation.clear();
    for (size_t i = 0; i < o.measured.size(); ++i) {
        const Output& y = model.outputs[o.measured[i]];
        const realsymbol s(names("innovation" + stage + "_" + y.name));
        o.signals.push_back({s.get_name(), s, measurements[i] - y.expr.subs(to_estimate), "y - h(x^) of `" + y.name + "`, stage " + stage, false});
        innovation.push_back(s);
    }
    std::vector<ex> rate;
    for (size_t i = 0; i < model.states.size(); ++i) {
        ex r = model.f(static_cast<unsigned>(i), 0);
        for (size_t j = 0; j < model.inputs.size(); ++j) r += model.g(static_cast<unsigned>(i), static_cast<unsigned>(j)) * model.inputs[j].symbol;
        for (size_t c = 0; c < d.gains.size(); ++c)
            r += d.inverse(static_cast<unsigned>(i), static_cast<unsigned>(c)) * d.gains[c] * innovation[d.row_output[c]];
        const realsymbol s(names("rate" + stage + "_" + model.states[i].name));
        o.signals.push_back({s.get_name(), s, simplify_nonsmooth(r.subs(to_estimate)),
                             "d/dt of the estimate of `" + model.states[i].name + "`, stage " + stage, false});
        rate.push_back(s);
    }
    return rate;
}

ex in_region(const ex& estimate, const ex& increment, const std::pair<double, double>& range) {
    return project_step(estimate, increment, exact_decimal(range.first), exact_decimal(range.second));
}

}  // namespace

namespace {

// The model's region, every state's `range`: required, the estimates are
// projected onto it.
std::vector<std::pair<double, double>> region_of(const ControllerKeys& keys, const Model& model) {
    std::vector<std::pair<double, double>> region;
    for (const State& s : model.states) {
        if (!s.range)
            keys.fail("high_gain saturates its estimates to the model's region against peaking: give [[state]] `" + s.name +
                      "` a range (range = [low, high], at " + s.where.str() + ")");
        region.push_back(*s.range);
    }
    return region;
}

Observability analysed(const ControllerKeys& keys, const Model& model, const Observer& o) {
    Observability a;
    try {
        a = observability(model, o.measured);
    } catch (const ExpressionTooLarge& e) {
        keys.fail(e.what());
    }
    if (!a.normal_form.available) keys.fail("no observability normal form from these measurements: " + a.normal_form.diagnostic);
    for (size_t i = 0; i < a.names.size(); ++i)
        if (a.normal_form.indices[i] == 0)
            keys.fail(*keys.get("measurements"), "measurements",
                      "`" + a.names[i] + "` adds nothing the measurements before it do not show (observability index 0): leave it out");
    return a;
}

// dPhi/dx^-1 = adj / det, each entry simplified, then regularised where it
// may divide by 0: `regularization` is required then, and only then (a
// singular dPhi/dx whose inverse divides by nothing needs none).
matrix normal_form_inverse(const ControllerKeys& keys, const Model& model, Observer& o, const ObservabilityNormalForm& nf,
                           Names& names) {
    const matrix adjoint = adjugate(nf.jacobian);
    const unsigned n = adjoint.rows();
    const realsymbol delta(names("regularization"));
    matrix inverse(n, n);
    bool divides = false;
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < n; ++j) {
            const ex entry = simplify_nonsmooth(adjoint(i, j) / nf.determinant);
            inverse(i, j) = entry.is_zero() ? entry : regularised_entry(entry, delta, model, divides);
        }
    std::string where;
    for (const SingularFactor& f : nf.singular_set) where += (where.empty() ? "" : " or ") + f.description;
    const Value* given = keys.get("regularization");
    if (divides && !given)
        keys.fail("dPhi/dx is singular where " + where +
                  ": give `regularization` = delta (1/F becomes F/(F^2 + delta^2) for each factor F of dPhi/dx's "
                  "inverse that vanishes there, in F's units)");
    if (!divides && given)
        keys.fail(*given, "regularization", "the inverse of dPhi/dx divides by nothing that vanishes: nothing to regularise");
    if (!divides) return inverse;
    const double value = keys.number(*given, "regularization");
    if (!(value > 0)) keys.fail(*given, "regularization", fmt::format("must be > 0, got {}", value));
    const std::string why = outside_double(exact_rational(value) * exact_rational(value));
    if (!why.empty()) keys.fail(*given, "regularization", "its square (the code computes delta^2) " + why);
    o.parameters.push_back({delta.get_name(), delta, value, "delta of the regularised inverse of dPhi/dx near " + where});
    return inverse;
}

// L per row: signals alpha_j / epsilon^j of the gains, which prepare() computes.
void gain_signals(Observer& o, Design& d, const std::vector<std::vector<double>>& alpha, const realsymbol& epsilon, Names& names) {
    const ObservabilityNormalForm& nf = d.observability.normal_form;
    for (size_t chain = 0; chain < nf.indices.size(); ++chain) {
        const std::string& y = d.observability.names[chain];
        for (int j = 1; j <= nf.indices[chain]; ++j) {
            const realsymbol a(names(fmt::format("alpha_{}_{}", y, j)));
            o.parameters.push_back({a.get_name(), a, alpha[chain][static_cast<size_t>(j - 1)],
                                    fmt::format("gain of row {} of the chain of `{}` at epsilon = 1", j, y)});
            const realsymbol l(names(fmt::format("l_{}_{}", y, j)));
            o.signals.push_back({l.get_name(), l, a / pow(epsilon, j), fmt::format("L: alpha_{}_{} / epsilon^{}", y, j, j), false});
            d.gains.push_back(l);
            d.row_output.push_back(chain);
        }
    }
}

// The previous measurement of output i, a state of the observer: it starts at
// the output's value at the initial estimate (0 where it has none there).
ex previous_measurement(Observer& o, const Model& model, size_t i, Names& names) {
    const Output& y = model.outputs[o.measured[i]];
    lst at = model.parameter_values();
    for (size_t k = 0; k < model.states.size(); ++k) at.append(model.states[k].symbol == numeric_of(o.states[k].initial));
    double initial = 0;
    try {
        initial = to_double(y.expr, at);
    } catch (const std::exception&) {  // undefined at the initial estimate: 0
    }
    const realsymbol s(names(y.name + "_previous"));
    o.states.push_back({s.get_name(), s, std::isfinite(initial) ? initial : 0.0, o.measurement_symbols[i],
                        "the previous measurement of `" + y.name + "`, for the first Heun stage", y.unit});
    return s;
}

void report(Observer& o, const Design& d, const std::vector<double>& largest_pole, double epsilon) {
    const ObservabilityNormalForm& nf = d.observability.normal_form;
    ReportItem phi{"The observability normal form z = Phi(x) the observer is derived in (" + nf.input_dependence + "):", {}};
    for (size_t r = 0; r < nf.coordinates.size(); ++r) phi.equations.emplace_back(fmt::format("\\Phi_{{{}}}", r + 1), nf.coordinates[r]);
    o.report.push_back(phi);
    ReportItem jac{"Its Jacobian dPhi/dx (nonzero entries) and the inverse the correction is mapped back with (regularised "
                   "where dPhi/dx is singular, 1/F -> F/(F^2 + delta^2)):", {}};
    for (unsigned i = 0; i < nf.jacobian.rows(); ++i)
        for (unsigned j = 0; j < nf.jacobian.cols(); ++j)
            if (!nf.jacobian(i, j).is_zero()) jac.equations.emplace_back(fmt::format("\\partial \\Phi_{{{}}} / \\partial x_{{{}}}", i + 1, j + 1), nf.jacobian(i, j));
    for (unsigned i = 0; i < d.inverse.rows(); ++i)
        for (unsigned j = 0; j < d.inverse.cols(); ++j)
            if (!d.inverse(i, j).is_zero()) jac.equations.emplace_back(fmt::format("(\\partial \\Phi / \\partial x)^{{-1}}_{{{}{}}}", i + 1, j + 1), d.inverse(i, j));
    o.report.push_back(jac);
    ReportItem gains{"The gains L_r = alpha_j / epsilon^j of row r of the normal form, row j of its measurement's chain (the "
                     "error poles are the poles at epsilon = 1 divided by epsilon):", {}};
    for (size_t r = 0; r < d.gains.size(); ++r)
        for (const Signal& s : o.signals)
            if (d.gains[r].is_equal(s.symbol)) gains.equations.emplace_back(fmt::format("L_{{{}}}", r + 1), s.expr);
    o.report.push_back(gains);
    double largest = 0;
    for (double p : largest_pole) largest = std::max(largest, p);
    o.report.push_back({fmt::format("Heun's step of the error dynamics is stable for dt |p| / epsilon < 2 (real poles p): "
                                    "dt < {:.6g} s at the spec's epsilon = {}. The estimates are projected onto the model's "
                                    "region after each stage (project_step), so they never peak out of it.",
                                    largest > 0 ? 2 * epsilon / largest : 0.0, epsilon),
                        {}});
}

}  // namespace

namespace {

// `epsilon`, > 0, with every gain alpha_j / epsilon^j the code computes a double.
double read_epsilon(const ControllerKeys& keys, const std::vector<std::vector<double>>& alpha, const std::vector<std::string>& names) {
    const Value* eps = keys.get("epsilon");
    if (!eps) keys.fail("missing key `epsilon`: the high-gain parameter (> 0; the gains are alpha_j / epsilon^j)");
    const double epsilon = keys.number(*eps, "epsilon");
    if (!(epsilon > 0)) keys.fail(*eps, "epsilon", fmt::format("must be > 0, got {}", epsilon));
    for (size_t chain = 0; chain < alpha.size(); ++chain)
        for (size_t j = 0; j < alpha[chain].size(); ++j) {
            const numeric gain = exact_rational(alpha[chain][j]) / exact_rational(epsilon).power(static_cast<long>(j + 1));
            const std::string why = outside_double(gain);
            if (!why.empty())
                keys.fail(*eps, "epsilon", fmt::format("the gain L_{} = alpha_{} / epsilon^{} of `{}` is {} {}", j + 1, j + 1, j + 1,
                                                       names[chain], number_text(gain), why));
        }
    return epsilon;
}

// Memory (the estimates, starting at 0 where the region holds it, else its
// middle; then the previous measurements) and Heun's step: the rate at the
// estimate with the previous measurement, the predictor, the rate there with
// the new one, the step; each stage projected onto the region.
void heun_step(Observer& o, const Model& model, const Design& d, Names& names) {
    const size_t n = model.states.size();
    std::vector<ex> estimate, predicted;
    for (size_t i = 0; i < n; ++i) {
        const State& s = model.states[i];
        const realsymbol hat(names(s.name + "_hat"));
        const double middle = d.region[i].first <= 0 && 0 <= d.region[i].second ? 0.0 : (d.region[i].first + d.region[i].second) / 2;
        o.states.push_back({hat.get_name(), hat, middle, 0, "estimate of `" + s.name + "`", s.unit});
        estimate.push_back(hat);
    }
    std::vector<ex> previous, current(o.measurement_symbols.begin(), o.measurement_symbols.end());
    for (size_t i = 0; i < o.measured.size(); ++i) previous.push_back(previous_measurement(o, model, i, names));
    std::vector<ex> innovation;
    const std::vector<ex> k1 = observer_rate(o, model, d, estimate, previous, "1", names, innovation);
    for (size_t i = 0; i < n; ++i) {
        const realsymbol p(names("predicted_" + model.states[i].name));
        o.signals.push_back({p.get_name(), p, in_region(estimate[i], o.dt * k1[i], d.region[i]),
                             "Heun's predictor of `" + model.states[i].name + "`, in the region", false});
        predicted.push_back(p);
    }
    const std::vector<ex> k2 = observer_rate(o, model, d, predicted, current, "2", names, innovation);
    // update() returns the new estimate (what the memory keeps), and reports
    // the second stage's innovations, y - h at the prediction.
    o.innovation = innovation;
    for (size_t i = 0; i < n; ++i) {
        const realsymbol next(names("next_" + model.states[i].name));
        o.signals.push_back({next.get_name(), next, in_region(estimate[i], o.dt * (k1[i] + k2[i]) / 2, d.region[i]),
                             "Heun's step of the estimate of `" + model.states[i].name + "`, in the region", false});
        o.states[i].next = next;
        o.estimate[i] = next;
        o.estimate_range[i] = d.region[i];
    }
}

}  // namespace

Observer high_gain_observer(const Model& model, const ControllerRequest& request) {
    const ControllerKeys keys(model, request, {"measurements", "poles", "alpha", "epsilon", "regularization"}, "[[observer]]");
    Observer o = start_observer(model, request, keys);
    o.doc = "high-gain observer in the observability normal form, estimates projected onto the model's region";
    Names names(model);
    Design d;
    d.region = region_of(keys, model);
    d.observability = analysed(keys, model, o);
    const ObservabilityNormalForm& nf = d.observability.normal_form;
    if (!nf.inputs_in_last_rows_only && std::find(nf.triangular.begin(), nf.triangular.end(), false) != nf.triangular.end())
        o.warnings.push_back("the normal form is not triangular in the inputs (" + nf.input_dependence +
                             "): the high-gain observer's convergence is not guaranteed for every input");
    std::vector<double> largest_pole;
    const std::vector<std::vector<double>> alpha = chain_gains(keys, o, nf.indices, d.observability.names, largest_pole);
    const double epsilon_value = read_epsilon(keys, alpha, d.observability.names);
    const realsymbol epsilon(names("epsilon"));
    o.parameters.push_back({epsilon.get_name(), epsilon, epsilon_value, "the high-gain parameter: error poles are the poles over it"});
    gain_signals(o, d, alpha, epsilon, names);
    d.inverse = normal_form_inverse(keys, model, o, nf, names);
    heun_step(o, model, d, names);
    report(o, d, largest_pole, epsilon_value);
    return o;
}

}  // namespace ctrlgen
