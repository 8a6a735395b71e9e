#include "synthesis/linearizing.hpp"

#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/factor_set.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace ctrlgen {

using namespace GiNaC;

namespace {

std::string pole_text(std::complex<double> p) {
    if (std::abs(p.imag()) < 1e-12 * (1 + std::abs(p.real()))) return fmt::format("{:.6g}", p.real());
    return fmt::format("{:.6g} {} {:.6g}i", p.real(), p.imag() < 0 ? "-" : "+", std::abs(p.imag()));
}

std::string pole_list(const std::vector<std::complex<double>>& poles) {
    std::string list;
    for (const auto& p : poles) list += (list.empty() ? "" : ", ") + pole_text(p);
    return list;
}

// In the order characteristic_roots() gives: by real part, largest first.
std::vector<std::complex<double>> sorted_poles(std::vector<std::complex<double>> poles) {
    std::sort(poles.begin(), poles.end(), [](auto a, auto b) {
        return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag();
    });
    return poles;
}

size_t right_half_plane(const std::vector<std::complex<double>>& roots) {
    return static_cast<size_t>(std::count_if(roots.begin(), roots.end(), [](auto p) { return p.real() >= 0; }));
}

// Why gains fail: the roots where the computed ones agree with the exact
// test (as many in the right half-plane as it counts), else the count.
std::string not_hurwitz_detail(const RouthHurwitz& test, const std::vector<std::complex<double>>& roots) {
    const size_t unstable = right_half_plane(roots);
    if (test.degenerate)
        return unstable > 0 ? "roots " + pole_list(roots)
                            : "a zero in the first column of the Routh array: roots on the imaginary axis or in the right half-plane";
    if (unstable == static_cast<size_t>(test.sign_changes)) return "roots " + pole_list(roots);
    return fmt::format("the Routh array, in exact arithmetic, has {} sign change{} in its first column: {} root{} in the "
                       "right half-plane",
                       test.sign_changes, test.sign_changes == 1 ? "" : "s", test.sign_changes,
                       test.sign_changes == 1 ? "" : "s");
}

// The report on an output's error dynamics: its poles and the settling
// time they set, or, for gains whose roots double cannot resolve (all in the
// left half-plane by the exact test, not all as computed), that.
std::string poles_report(const std::string& output, int r, const std::vector<std::complex<double>>& poles) {
    if (right_half_plane(poles) > 0)
        return fmt::format("Output `{}`: the error dynamics y^({}) + ... are stable (Routh-Hurwitz, exact); their poles "
                           "cannot be computed reliably in double precision.",
                           output, r);
    double slowest = -1e300;
    for (const auto& p : poles) slowest = std::max(slowest, p.real());
    return fmt::format("Output `{}`: the error dynamics y^({}) + ... have the poles {}; the slowest, "
                       "{:.6g} 1/s, sets a 2 % settling time of about {:.3g} s (4/|Re p|, more with "
                       "repeated or complex poles).",
                       output, r, pole_list(poles), slowest, 4.0 / std::abs(slowest));
}

}  // namespace

// Gains alpha_i^0..alpha_i^(r_i-1) for every output, from `gains` or `poles`.
std::vector<std::vector<double>> read_gains(const ControllerKeys& keys, const Derivation& d, std::vector<ReportItem>& report) {
    const Value* gains = keys.get("gains");
    const Value* poles = keys.get("poles");
    if (gains && poles) keys.fail(*poles, "poles", "give either `gains` or `poles`, not both");
    if (!gains && !poles) keys.fail("needs `gains` (alpha^0..alpha^(r-1) per output) or `poles` (r per output)");
    const std::string key = gains ? "gains" : "poles";
    const Value& value = gains ? *gains : *poles;
    std::vector<std::vector<double>> rows;
    std::vector<std::vector<std::complex<double>>> pole_rows;
    if (gains) {
        rows = keys.number_rows(value, key);
    } else {
        pole_rows = keys.pole_rows(value, key);
        for (const auto& row : pole_rows) rows.push_back(characteristic_coefficients(row));
    }
    if (rows.size() != d.outputs.size())
        keys.fail(value, key, fmt::format("{} row{} for {} output{}", rows.size(), rows.size() == 1 ? "" : "s",
                                          d.outputs.size(), d.outputs.size() == 1 ? "" : "s"));
    for (size_t i = 0; i < rows.size(); ++i) {
        const int r = *d.outputs[i].relative_degree;
        const size_t count = gains ? rows[i].size() : pole_rows[i].size();
        if (count != static_cast<size_t>(r))
            keys.fail(value.items[i], key,
                      fmt::format("output `{}` has relative degree {}, so it needs {} {} ({}), got {}", d.output_names[i],
                                  r, r, gains ? "gains" : "poles",
                                  gains ? fmt::format("alpha^0..alpha^{}", r - 1) : std::string("one per derivative"), count));
        // Poles are checked as given (pole_rows makes the complex ones
        // conjugate pairs); gains by the Routh-Hurwitz test, which holds where
        // roots computed in double do not (poles -1000..-5000, -1..-16).
        std::vector<std::complex<double>> poles_of_row;
        if (!gains) {
            for (const auto& p : pole_rows[i])
                if (p.real() >= 0) keys.fail(value.items[i], key, "pole " + pole_text(p) + " is not in the open left half-plane");
            poles_of_row = sorted_poles(pole_rows[i]);
        } else {
            poles_of_row = characteristic_roots(rows[i]);
            const RouthHurwitz test = routh_hurwitz(rows[i]);
            if (!test.hurwitz)
                keys.fail(value.items[i], key, "the gains of output `" + d.output_names[i] +
                                                   "` do not make s^r + alpha^(r-1) s^(r-1) + ... + alpha^0 Hurwitz (" +
                                                   not_hurwitz_detail(test, poles_of_row) + ")");
        }
        report.push_back({poles_report(d.output_names[i], r, poles_of_row), {}});
    }
    return rows;
}


std::vector<std::vector<LawParameter>> gain_parameters(const Derivation& d, const std::vector<std::vector<double>>& gains) {
    std::vector<std::vector<LawParameter>> alpha(gains.size());
    for (size_t i = 0; i < gains.size(); ++i)
        for (size_t k = 0; k < gains[i].size(); ++k) {
            const std::string name = fmt::format("alpha_{}_{}", d.output_names[i], k);
            alpha[i].push_back({name, realsymbol(name), gains[i][k], fmt::format("alpha^{} of output {}", k, d.output_names[i])});
        }
    return alpha;
}

void read_tracking(const ControllerKeys& keys, const Derivation& d, Law& law) {
    if (!keys.flag("tracking")) return;
    for (size_t i = 0; i < d.outputs.size(); ++i)
        add_reference(law, keys.model(), d.output_names[i], *d.outputs[i].relative_degree);
    law.report.push_back({"The law tracks a reference per output: v_i = y_d^(r) - sum_k alpha^k (L_f^k h_i - y_d^(k)), so the "
                          "error e = y - y_d obeys e^(r) + alpha^(r-1) e^(r-1) + ... + alpha^0 e = 0 wherever the law is defined. "
                          "The caller passes y_d and its derivatives up to the relative degree (Reference<Scalar>: one field per output, "
                          "entry k the k-th derivative); all zero is regulation to y = 0.",
                          {}});
}

matrix new_inputs(const Derivation& d, const std::vector<std::vector<LawParameter>>& alpha,
                  const std::vector<Reference>& references) {
    matrix v(static_cast<unsigned>(d.outputs.size()), 1);
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        const size_t r = alpha[i].size();
        ex vi = references.empty() ? ex(0) : ex(references[i].derivatives[r]);
        for (size_t k = 0; k < r; ++k) {
            const ex error = references.empty() ? d.outputs[i].lie_f[k] : d.outputs[i].lie_f[k] - references[i].derivatives[k];
            vi -= alpha[i][k].symbol * error;
        }
        v(static_cast<unsigned>(i), 0) = simplify_nonsmooth(vi);
    }
    return v;
}

std::vector<ex> linearizing_inputs(const Derivation& d, const matrix& v) {
    const matrix numerator = law_numerator(d.decoupling, v);
    std::vector<ex> u;
    for (unsigned j = 0; j < numerator.rows(); ++j) u.push_back(simplify_nonsmooth(numerator(j, 0) / d.decoupling.determinant));
    return u;
}

namespace {

// The band's factor F = scale * target: target the one factor of F (in its
// normal form, symbolic/factor_set.hpp) that depends on the states (on
// anything but numbers when no states are given), scale the rest.
std::optional<std::pair<ex, ex>> split_band_factor(const ex& factor, const lst& x) {
    const Factorization f = factorize(factor);
    std::optional<ex> target;
    ex scale = f.constant;
    for (const auto& [piece, k] : f.factors) {
        const bool is_target = x.nops() == 0 ? true : depends_on(piece, x);
        if (!is_target) {
            scale *= pow(piece, k);
        } else {
            if (target || k != 1) return std::nullopt;
            target = piece;
        }
    }
    if (!target) return std::nullopt;
    return std::make_pair(*target, scale);
}

}  // namespace

// The band is a region of the state space (around part of the singular set
// of the decoupling matrix, a function of x): an `around` that reads an input
// or a disturbance would make the law's mode depend on what it computes.
void check_band_is_around_states(const ControllerKeys& keys, const Value& around, const GiNaC::ex& factor) {
    const Model& model = keys.model();
    for (const auto* group : {&model.inputs, &model.disturbances})
        for (const Variable& v : *group)
            if (factor.has(v.symbol))
                keys.fail(around, "singular_band.around",
                          "must be a function of the states, not of the " +
                              std::string(group == &model.inputs ? "input" : "disturbance") + " `" + v.name + "`");
    bool has_state = false;
    for (const State& x : model.states) has_state = has_state || factor.has(x.symbol);
    if (!has_state) keys.fail(around, "singular_band.around", "must depend on a state (the band is a region of the state space)");
}

namespace {

std::string set_text(const std::vector<SingularFactor>& set) {
    std::string parts;
    for (const auto& f : set) parts += (parts.empty() ? "" : ", ") + f.description;
    return parts.empty() ? "empty" : parts;
}

}  // namespace

// `around` must be one factor of the singular set, times constants: a band
// around anything else holds nothing the law divides by.
void check_band_is_around_a_factor(const ControllerKeys& keys, const Value& around, const GiNaC::ex& factor,
                                   const Decoupling& decoupling) {
    const lst x = keys.model().state_symbols();
    const auto split = split_band_factor(factor, x);
    if (!split)
        keys.fail(around, "singular_band.around",
                  "`" + to_text(factor) + "` is not one factor (times constants): name one factor of the singular set (" +
                      set_text(decoupling.singular_set) + ")");
    const std::string key = to_text(split->first);
    for (const SingularFactor& f : decoupling.singular_set)
        if (to_text(f.factor) == key) return;
    for (const DroppedFactor& f : decoupling.dropped)
        if (to_text(f.factor) == key)
            keys.fail(around, "singular_band.around",
                      "`" + to_text(factor) + "` never vanishes, so there is no band to place around it: " + f.reason);
    keys.fail(around, "singular_band.around",
              "`" + to_text(factor) + "` is not a factor of the singular set (" + set_text(decoupling.singular_set) + ")");
}

std::optional<Band> read_band(const ControllerKeys& keys, const Derivation& d, const std::vector<std::string>& allowed_laws) {
    const Value* table = keys.get("singular_band");
    if (!table) return std::nullopt;
    keys.check_table(*table, "singular_band", {"around", "epsilon", "law", "k"});
    Band band;
    band.where = table;
    const auto& set = d.decoupling.singular_set;
    if (const Value* around = table->find("around")) {
        band.factor = parse_expression(keys.model(), keys.string(*around, "singular_band.around"), around->where,
                                       keys.owner() + ": key `singular_band.around`");
        check_band_is_around_states(keys, *around, band.factor);
        check_band_is_around_a_factor(keys, *around, band.factor, d.decoupling);
    } else {
        if (set.size() != 1) {
            std::string parts;
            for (const auto& f : set) parts += (parts.empty() ? "" : ", ") + f.description;
            keys.fail(*table, "singular_band", "the singular set has " + std::to_string(set.size()) + " parts (" + parts +
                                                   "): name the one the band is around with `around`");
        }
        band.factor = set[0].factor;
    }
    const Value* epsilon = table->find("epsilon");
    if (!epsilon) keys.fail(*table, "singular_band", "missing key `epsilon` (the band is |" + to_text(band.factor) + "| <= epsilon)");
    band.epsilon = keys.number(*epsilon, "singular_band.epsilon");
    if (!(band.epsilon > 0)) keys.fail(*epsilon, "singular_band.epsilon", "must be positive");
    const Value* law = table->find("law");
    band.law = law ? keys.string(*law, "singular_band.law") : "regularized";
    if (std::find(allowed_laws.begin(), allowed_laws.end(), band.law) == allowed_laws.end())
        keys.fail(law ? *law : *table, "singular_band.law", "unknown band law `" + band.law + "` (known: " + one_of(allowed_laws) + ")");
    const Value* k = table->find("k");
    if (band.law == "sign") {
        if (!k) keys.fail(*table, "singular_band", "law = \"sign\" needs the gain `k` (u = -k sign(" + to_text(band.factor) + "))");
        band.k = keys.number(*k, "singular_band.k");
    } else if (k) {
        keys.fail(*k, "singular_band.k", "only law = \"sign\" takes a gain k");
    }
    return band;
}

std::optional<BandInterval> band_interval(const ex& factor, double epsilon, const lst& x, const lst& parameter_values,
                                          const lst& point) {
    const ex at_point = point.nops() ? factor.subs(point) : factor;
    const auto linear = linear_in_one_state(at_point, x);
    if (!linear) return std::nullopt;
    try {
        const double slope = to_double(linear->slope, parameter_values), rest = to_double(linear->rest, parameter_values);
        if (slope == 0 || !std::isfinite(slope) || !std::isfinite(rest)) return std::nullopt;
        const double a = (-rest - epsilon) / slope, b = (-rest + epsilon) / slope;
        return BandInterval{linear->state, std::min(a, b), std::max(a, b)};
    } catch (const std::exception&) {  // not a number at the parameters
        return std::nullopt;
    }
}

std::string band_factor_text(const Model& model, const ex& factor) {
    if (const auto linear = linear_in_one_state(factor, model.state_symbols()))
        return to_text(simplify(linear->slope) * linear->state + linear->rest);
    return to_text(factor);
}

std::string band_meaning(const Model& model, const ex& factor, double epsilon) {
    const lst x = model.state_symbols();
    std::string text = fmt::format("|{}| <= epsilon = {}", band_factor_text(model, factor), epsilon);
    for (const ex& state : x)
        if (factor.is_equal(state) || (-factor).is_equal(state)) return text;  // the interval would repeat it
    if (const auto interval = band_interval(factor, epsilon, x, model.parameter_values()))
        text += fmt::format(", i.e. {} in [{:.6g}, {:.6g}] at the spec's parameters", to_text(interval->state), interval->low,
                            interval->high);
    return text;
}

namespace {

// Holds the band's factor at the band's edge wherever the law divides by it:
// every denominator (and |denominator|) is factored, and each factor that is
// the band's target, in whatever form the law writes it (expanded, times
// constants, inside a definition), is replaced by its value at the edge.
// The replacement is built from the normal forms of the factors, so the
// result does not depend on the form (or the term order) the law came in.
class HoldAtEdge : public map_function {
public:
    HoldAtEdge(const ex& target, const ex& at_edge, const ex& magnitude_at_edge)
        : target_(target), key_(to_text(target)), at_edge_(at_edge), magnitude_(magnitude_at_edge),
          symbols_(symbols_of(target)) {}

    ex operator()(const ex& e) override {
        if (is_a<power>(e) && is_a<numeric>(e.op(1)) && ex_to<numeric>(e.op(1)).is_negative() && reaches(e.op(0))) {
            const bool absolute = is_ex_the_function(e.op(0), abs);
            const ex base = absolute ? e.op(0).op(0) : e.op(0);
            const Factorization f = split(base);
            int multiplicity = 0;
            ex rest = f.constant;
            for (const auto& [piece, k] : f.factors) {
                if (to_text(piece) == key_) multiplicity += k;
                else rest *= pow((*this)(piece), k);
            }
            if (multiplicity == 0) return e.map(*this);
            const ex k = e.op(1);
            const bool integer = ex_to<numeric>(k).is_integer();
            const ex held = absolute || !integer ? magnitude_ : at_edge_;
            return pow(absolute ? abs(rest) : rest, k) * pow(held, multiplicity * k);
        }
        if (is_exactly_a<definition>(e) && divides(ex_to<definition>(e).expression()))
            return (*this)(ex_to<definition>(e).expression());
        return e.map(*this);
    }

    // True when e still divides by the target somewhere (in a definition too).
    bool divides(const ex& e) {
        if (is_a<power>(e) && is_a<numeric>(e.op(1)) && ex_to<numeric>(e.op(1)).is_negative() && reaches(e.op(0))) {
            const ex base = is_ex_the_function(e.op(0), abs) ? e.op(0).op(0) : e.op(0);
            for (const auto& [piece, k] : split(base).factors)
                if (to_text(piece) == key_ && k > 0) return true;
        }
        if (is_exactly_a<definition>(e)) {
            const void* id = ex_to<definition>(e).identity();
            const auto found = definitions_.find(id);
            if (found != definitions_.end()) return found->second;
            const bool result = divides(ex_to<definition>(e).expression());
            definitions_.emplace(id, result);
            kept_.push_back(e);
            return result;
        }
        for (size_t i = 0; i < e.nops(); ++i)
            if (divides(e.op(i))) return true;
        return false;
    }

private:
    bool reaches(const ex& e) const {
        for (const ex& s : symbols_)
            if (e.has(s)) return true;
        return false;
    }
    // A denominator's factors; its definitions written out when only that
    // shows the target (a definition D = x1*k hides the factor x1).
    Factorization split(const ex& base) {
        const std::string key = to_text(base);
        const auto found = splits_.find(key);
        if (found != splits_.end()) return found->second;
        Factorization f = factorize(base);
        bool found_target = false;
        for (const auto& [piece, k] : f.factors) found_target = found_target || (to_text(piece) == key_ && k > 0);
        if (!found_target && !definitions_in(base).empty()) {
            Factorization written_out = factorize(without_definitions(base));
            for (const auto& [piece, k] : written_out.factors)
                if (to_text(piece) == key_ && k > 0) f = written_out;
        }
        splits_.emplace(key, f);
        return f;
    }

    ex target_;
    std::string key_;
    ex at_edge_, magnitude_;
    std::vector<ex> symbols_;
    std::map<std::string, Factorization> splits_;
    std::map<const void*, bool> definitions_;
    std::vector<ex> kept_;  // keeps the definitions whose identities are keys alive
};

}  // namespace

std::optional<ex> regularized(const ex& u, const ex& factor, const ex& epsilon, const lst& x) {
    const auto split = split_band_factor(factor, x);
    if (!split) return std::nullopt;
    const auto& [target, scale] = *split;
    // factor = scale * target is held at epsilon side(factor): target at that over scale.
    HoldAtEdge hold(target, epsilon * side(factor) / scale, epsilon / abs(scale));
    const ex held = simplify_nonsmooth(hold(u));
    if (hold.divides(held)) return std::nullopt;
    return held;
}

}  // namespace ctrlgen
