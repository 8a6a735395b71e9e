#include "pipeline.hpp"

#include "analysis/lie.hpp"
#include "emit/cpp_emitter.hpp"
#include "emit/report.hpp"
#include "generated_numbers.hpp"
#include "passes/factor_sums.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "synthesis/linearizing.hpp"
#include "synthesis/methods.hpp"

#include "symbolic/canonical.hpp"
#include "symbolic/expression_size.hpp"

#include <cln/float.h>
#include <fmt/format.h>

#include <cmath>

#include <map>
#include <set>
#include <stdexcept>

namespace ctrlgen {

namespace {

// The names a law adds (its gains, signals and states) must differ from the
// spec's: generated code and the canonical forms the printer shares terms by
// know a quantity by its name, so a gain or signal `v_y` beside a parameter
// `v_y` would be one quantity, and the law wrong. (The law's inputs are the
// model's, by design.)
// Every name the spec gives, with what it names.
std::map<std::string, std::string> spec_names_of(const Model& model) {
    std::map<std::string, std::string> spec_names;
    for (const Parameter& p : model.parameters) spec_names[p.name] = "parameter";
    for (const State& x : model.states) spec_names[x.name] = "state";
    for (const Variable& v : model.inputs) spec_names[v.name] = "input";
    for (const Variable& v : model.disturbances) spec_names[v.name] = "disturbance";
    for (const Definition& d : model.definitions) spec_names[d.name] = "definition";
    for (const Definition& d : model.intermediates) spec_names[d.name] = "intermediate";
    for (const MatrixDefinition& d : model.matrices) spec_names[d.name] = "matrix definition";
    for (const Output& o : model.outputs) spec_names[o.name] = "output";
    return spec_names;
}

void check_law_names(const Model& model, const ControllerRequest& request, const Law& law) {
    const std::map<std::string, std::string> spec_names = spec_names_of(model);
    auto check = [&](const std::string& name, const char* what) {
        const auto it = spec_names.find(name);
        if (it == spec_names.end()) return;
        throw SpecError(model.location_of(name).line > 0 ? model.location_of(name) : request.where,
                        "the " + it->second + " `" + name + "` has the name of a " + what + " of [[controller]] `" + request.name +
                            "` (method " + request.method + ", at " + request.where.str() +
                            "): rename the " + it->second + " (the generated law would take one for the other)");
    };
    for (const LawParameter& p : law.parameters) check(p.name, "gain");
    for (const Signal& sig : law.signals) check(sig.name, "signal");
    for (const ControllerState& z : law.states) check(z.name, "state");
    // A reference is a symbol of the law beside its own gains, signals and
    // states, which the generated code also knows by name.
    std::set<std::string> own;
    for (const LawParameter& p : law.parameters) own.insert(p.name);
    for (const Signal& sig : law.signals) own.insert(sig.name);
    for (const ControllerState& z : law.states) own.insert(z.name);
    for (const Reference& r : law.references)
        for (const GiNaC::realsymbol& derivative : r.derivatives) {
            check(derivative.get_name(), "reference");
            if (own.count(derivative.get_name()))
                throw SpecError(request.where, "[[controller]] `" + request.name + "`: the reference `" + derivative.get_name() +
                                                   "` has the name of one of the law's own gains, signals or states");
        }
}

std::string joined_descriptions(const std::vector<std::string>& parts) {
    std::string s;
    for (const std::string& p : parts) s += (s.empty() ? "" : ", ") + p;
    return s;
}

// What would work instead of a law the guard refuses.
// The spec's other choices of as many outputs as inputs whose zero dynamics
// are stable (or absent) at their equilibrium: at most 20 choices judged.
std::string stable_output_choices(const Model& model, const HeldOutputs& held, Analyses& analyses) {
    const size_t m = model.inputs.size(), p = model.outputs.size();
    if (m == 0 || p < m || p > 12) return {};
    std::vector<size_t> choice(m);
    for (size_t i = 0; i < m; ++i) choice[i] = i;
    std::string found;
    for (int judged = 0; judged < 20; ++judged) {
        std::string names;
        for (size_t i : choice) names += (names.empty() ? "" : ", ") + model.outputs[i].name;
        if ("outputs " + names != held.what) {
            const ZeroDynamicsKind kind = analyses.derivation(choice).zero_dynamics.kind;
            if (kind == ZeroDynamicsKind::stable || kind == ZeroDynamicsKind::none)
                found += (found.empty() ? "" : "; ") + names + " (" + zero_dynamics_word(kind) + ")";
        }
        // The next choice in lexicographic order.
        size_t k = m;
        while (k > 0 && choice[k - 1] == p - m + k - 1) --k;
        if (k == 0) break;
        ++choice[k - 1];
        for (size_t i = k; i < m; ++i) choice[i] = choice[i - 1] + 1;
    }
    return found;
}

std::string remedies(const Model& model, const HeldOutputs& held, Analyses& analyses) {
    const std::string others = stable_output_choices(model, held, analyses);
    std::string s = others.empty() ? " What would work instead: another choice of outputs (one whose zero dynamics are stable at "
                                     "the operating point; none of the spec's other outputs is)"
                                   : " What would work instead: the spec's outputs " + others +
                                         ", whose zero dynamics are stable at their equilibrium (`outputs = [...]`)";
    if (analyses.has_flatness()) {
        std::string flat;
        for (const FlatOutputCandidate& c : analyses.flatness().candidates)
            if (c.valid && !c.outputs.empty()) {
                std::string one;
                for (const GiNaC::ex& y : c.outputs) one += (one.empty() ? "" : ", ") + to_text(y);
                flat += (flat.empty() ? "(" : "; (") + one + ")";
            }
        s += flat.empty() ? "; the flatness analysis found no flat outputs" : "; the flat outputs " + flat +
                                                                                  " the flatness analysis found (method flat_linearization, no zero dynamics)";
    } else {
        s += "; flat outputs, which have no zero dynamics (`ctrlgen analyze --flatness` looks for them)";
    }
    const Equilibrium& e = held.zero_dynamics.equilibrium;
    if (e.found) {
        const size_t rank = controllability_rank_at(model, e);
        if (rank == model.states.size())
            s += "; a linear design at the equilibrium (its linearisation is controllable, rank " + std::to_string(rank) +
                 ": `ctrlgen analyze --at` gives A and B there)";
        else if (rank > 0)
            s += "; the linearisation at the equilibrium is not controllable (rank " + std::to_string(rank) + " < " +
                 std::to_string(model.states.size()) + "), so no linear design stabilises it there either";
    }
    return s + ". `zero_dynamics = \"accept_unstable\"` generates this law anyway, with a warning.";
}

// Whether the law's band holds it at the operating point: |factor(x*)| <= epsilon.
bool inside_band(const Model& model, const HeldOutputs& held) {
    if (held.band_factor.is_zero() || !held.zero_dynamics.equilibrium.found) return false;
    const auto value = value_at_equilibrium(model, held.zero_dynamics.equilibrium, held.band_factor);
    return !value || std::fabs(*value) <= held.band_epsilon;
}

// What a band covers at the operating point, in the spec's terms: appended to
// the doc of the law's `epsilon` (the header's comment) and to its report.
void state_band_at_operating_point(const Model& model, Law& law, const HeldOutputs& held) {
    const Equilibrium& e = held.zero_dynamics.equilibrium;
    if (held.band_factor.is_zero() || !e.found) return;
    // Each state of the factor, the others at the operating point.
    std::string covered;
    for (size_t k = 0; k < model.states.size(); ++k) {
        if (!held.band_factor.has(model.states[k].symbol)) continue;
        GiNaC::lst others;
        for (size_t i = 0; i < model.states.size(); ++i)
            if (i != k) others.append(model.states[i].symbol == numeric_of(e.x[i]));
        const auto interval =
            band_interval(held.band_factor, held.band_epsilon, model.state_symbols(), model.parameter_values(), others);
        if (interval)
            covered += (covered.empty() ? "" : ", ") + to_text(interval->state) + " in [" + stable_text(interval->low) + ", " +
                       stable_text(interval->high) + "]";
    }
    if (covered.empty()) return;
    const std::string text =
        held.what + ": at the operating point (" + equilibrium_text(model, e) + ") the band covers " + covered + " (each with the other states there)";
    for (LawParameter& p : law.parameters)
        if (p.name == "epsilon") p.doc += "; " + text;
    law.report.push_back({text + ".", {}});
}

// The guard: a law that holds outputs whose zero dynamics are unstable or
// undecided at the operating point, or whose operating point is on its
// singular set outside a band, cannot stabilise the plant there; it is
// refused unless the spec accepts it. Marginal zero dynamics and a band
// around the operating point are warned of.
void guard(const Model& model, const ControllerRequest& request, Law& law, Analyses& analyses) {
    if (law.held_outputs.empty()) return;
    const std::string who = "[[controller]] `" + request.name + "` (" + request.method + "): ";
    bool some_regular = false;
    for (const HeldOutputs& held : law.held_outputs)
        some_regular = some_regular || !held.zero_dynamics.on_singular_set() || inside_band(model, held);
    for (const HeldOutputs& held : law.held_outputs) {
        state_band_at_operating_point(model, law, held);
        const ZeroDynamicsVerdict& v = held.zero_dynamics;
        const std::string point = v.equilibrium.found ? equilibrium_text(model, v.equilibrium) : std::string();
        if (inside_band(model, held))
            law.warnings.push_back(who + held.what + ": the operating point " + point + " is inside the singular band |" +
                                   band_factor_text(model, held.band_factor) + "| <= " + fmt::format("{}", held.band_epsilon) +
                                   ": the law runs its band law there, not the linearizing law");
        else if (v.on_singular_set() && !some_regular)
            throw SpecError(request.where, who + "refused: " + held.what + ": the operating point " + point +
                                               " is on the singular set of the law (" + joined_descriptions(v.singular_at_equilibrium) +
                                               "), where it divides by zero, and no `singular_band` surrounds it. Add a "
                                               "`singular_band` around that factor, or choose outputs whose law is defined there.");
        const bool bad = v.kind == ZeroDynamicsKind::unstable || v.kind == ZeroDynamicsKind::undecided;
        if (bad && !law.accepts_unstable_zero_dynamics)
            throw SpecError(request.where, who + "refused: " + held.what + ": " + v.verdict + "." + remedies(model, held, analyses));
        if (bad)
            law.warnings.push_back(who + held.what + ": generated although the zero dynamics are " + zero_dynamics_word(v.kind) +
                                   " (zero_dynamics = \"accept_unstable\"): " + v.verdict);
        if (v.kind == ZeroDynamicsKind::marginal) law.warnings.push_back(who + held.what + ": " + v.verdict);
    }
}

// The printer writes each definition out where it is used: one subterm,
// which its CSE computes once, but built as a tree, once per path to it, so
// definitions that use each other several times (d2 = d1*(d1 + 1) writes d1
// out twice; 24 such levels, 2^24 times) would take hours and gigabytes to
// print. Refused before the printer, at the expression's line; analyze,
// which prints definitions by name, still works.
constexpr size_t kMaxPrintedNodes = 2000000;  // about 10 s and 1 GB of the printer's

void check_printable(const GiNaC::ex& e, const Location& where, const std::string& what) {
    if (tree_size(e, kMaxPrintedNodes, Definitions::written_out) > kMaxPrintedNodes)
        throw SpecError(where, what + ": written out with the definitions it uses, it has more than " +
                                   std::to_string(kMaxPrintedNodes) +
                                   " terms (a definition used twice in the next one is written out twice, and so on down "
                                   "the chain); the generated code writes definitions out where they are used, so this "
                                   "cannot be generated: use each definition fewer times in the next (analyze still works)");
}

// A number of the derivation past double's range in CLN's floats, which
// say nowhere where it came from: at the line of the parameter with the
// smallest nonzero magnitude (underflow) or the largest (overflow), the
// likeliest cause, else at the spec.
SpecError beyond_double(const Model& model, bool underflow) {
    const Parameter* extreme = nullptr;
    for (const Parameter& p : model.parameters)
        if (p.value != 0 && (!extreme || (underflow ? std::fabs(p.value) < std::fabs(extreme->value)
                                                    : std::fabs(p.value) > std::fabs(extreme->value))))
            extreme = &p;
    const std::string what = underflow ? "falls below double's range (floating-point underflow)"
                                       : "is beyond double's range (floating-point overflow)";
    if (!extreme)
        return SpecError(Location{model.file, 0}, "a number of the derivation " + what + ": rescale the spec's units");
    return SpecError(extreme->where, fmt::format("parameter `{}` = {}: a number of the derivation {}: this parameter, the "
                                                 "spec's {} in magnitude, is the likeliest cause (rescale the units)",
                                                 extreme->name, extreme->value, what, underflow ? "smallest" : "largest"));
}

// A law on the estimate of an observer that was refused has no estimate to
// act on: refused too, saying why.
void refuse_on_refused_estimator(const ControllerRequest& request, const Law& law, const std::vector<Refusal>& refusals) {
    for (const Refusal& r : refusals)
        if (r.observer && r.controller == law.estimator)
            throw SpecError(request.where, "[[controller]] `" + request.name + "`: refused: its estimator, [[observer]] `" +
                                               r.controller + "`, was refused (" + r.message + ")");
}

}  // namespace

void check_printable(const Compiled& c) {
    const Model& m = c.model;
    GiNaC::matrix rates(static_cast<unsigned>(m.states.size()), 1);
    for (size_t i = 0; i < m.states.size(); ++i) {
        check_printable(m.states[i].rate, m.states[i].rate_where, "the rate of state `" + m.states[i].name + "`");
        rates(static_cast<unsigned>(i), 0) = m.states[i].rate;
    }
    for (const Output& y : m.outputs) check_printable(y.expr, y.expr_where, "output `" + y.name + "`");
    // The model header's Jacobians, where derivatives of definitions are written out too.
    const GiNaC::matrix A = jacobian(rates, m.state_symbols());
    for (unsigned i = 0; i < A.rows(); ++i)
        for (unsigned j = 0; j < A.cols(); ++j)
            check_printable(A(i, j), m.states[i].rate_where, "the Jacobian of the rate of state `" + m.states[i].name + "`");
    for (const Law& law : c.laws) {
        Location where{m.file, 0};
        for (const ControllerRequest& r : m.controllers)
            if (r.name == law.name) where = r.where;
        const std::string what = "[[controller]] `" + law.name + "` (" + law.method + ")";
        for (const Signal& sig : law.signals) check_printable(sig.expr, where, what + ", its signal `" + sig.name + "`");
        for (const ControllerState& z : law.states) check_printable(z.derivative, where, what + ", its state `" + z.name + "`");
        for (const Mode& mode : law.modes)
            for (const GiNaC::ex& u : mode.outputs) check_printable(u, where, what + ", its mode `" + mode.name + "`");
    }
}

Law printed_law(const Model& model, const Law& law) {
    std::set<std::string> parameters, reserved;
    for (const Parameter& p : model.parameters) parameters.insert(p.name);
    for (const LawParameter& p : law.parameters) parameters.insert(p.name);
    for (const auto& [name, what] : spec_names_of(model)) reserved.insert(name);
    return factor_sums(law, parameters, reserved);
}


Compiled compile_model(Model model, const CompileOptions& options) {
    const Location spec{model.file, 0};
    try {
        Compiled c;
        check_model_numbers(model);  // before the analyses, which a number beyond double's range misleads
        Analyses analyses(model);
        c.derivation = analyses.derivation();
        bool flat = options.flatness;
        for (const ControllerRequest& request : model.controllers) flat = flat || request.method == "flat_linearization";
        // Run before the controllers, so that what the report shows is what they used.
        if (flat) analyses.flatness();
        for (const ControllerRequest& request : model.observers) {
            try {
                c.observers.push_back(synthesise_observer(model, request));
            } catch (const SpecError& e) {
                if (!options.keep_refusals) throw;
                c.refusals.push_back({request.name, e.what(), true});
            }
        }
        for (const ControllerRequest& request : model.controllers) {
            try {
                Law law = synthesise(model, request, analyses);
                refuse_on_refused_estimator(request, law, c.refusals);
                for (const Observer& o : c.observers)
                    if (o.name == law.estimator) law.estimator_measurements = o.measured.size();
                check_law_numbers(model, request, law);
                check_law_names(model, request, law);
                guard(model, request, law, analyses);
                c.laws.push_back(std::move(law));
            } catch (const SpecError& e) {
                if (!options.keep_refusals) throw;
                c.refusals.push_back({request.name, e.what()});
            }
        }
        if (analyses.has_flatness()) c.flatness = analyses.flatness();
        // The textbook remedy for the spec's outputs, shown by analyze even when no controller asks for it.
        const Decoupling& spec_decoupling = c.derivation.decoupling;
        if (spec_decoupling.singular_everywhere && spec_decoupling.A.rows() == spec_decoupling.A.cols()) {
            try {
                analyses.dynamic_extension();
            } catch (const ExpressionTooLarge&) {  // only a report: the spec's controllers did not ask for it
            }
        }
        for (const Analyses::Extended* extended : analyses.extensions()) {
            ExtendedOutputs e{extended->extension, {}};
            if (extended->analyses)
                for (const SingularFactor& f : extended->analyses->derivation().decoupling.singular_set) e.singular_set.push_back(f.description);
            c.extensions.push_back(std::move(e));
        }
        c.model = std::move(model);
        return c;
    } catch (const ExpressionTooLarge& e) {
        // Where no output could be named (the flatness search, a method's own derivatives).
        throw SpecError(spec, e.what());
    } catch (const cln::floating_point_underflow_exception&) {
        // CLN's floats stop at about 1e-323 (a subnormal parameter times another small number).
        throw beyond_double(model, true);
    } catch (const cln::floating_point_overflow_exception&) {
        throw beyond_double(model, false);
    }
}

Compiled compile_spec(const std::string& path, const CompileOptions& options) {
    return compile_model(parse_spec_file(path), options);
}

std::vector<std::pair<std::string, std::string>> generated_files(const Compiled& c) {
    if (!c.refusals.empty()) {
        std::string all;
        for (const Refusal& r : c.refusals) all += (all.empty() ? "" : "\n") + r.message;
        throw RefusedControllers(all);
    }
    check_printable(c);
    std::vector<std::pair<std::string, std::string>> files;
    const std::string folder = c.model.name + "/";
    files.emplace_back(folder + "model.hpp", model_header(c.model));
    std::vector<Law> printed;
    for (const Law& law : c.laws) printed.push_back(printed_law(c.model, law));
    for (const Law& law : printed) files.emplace_back(folder + law.name + ".hpp", controller_header(c.model, law));
    for (const Observer& o : c.observers) files.emplace_back(folder + o.name + ".hpp", observer_header(c.model, o));
    files.emplace_back(folder + "derivation.md", derivation_report(c.model, c.derivation, c.flatness ? &*c.flatness : nullptr, c.laws,
                                                                   c.observers, check::check_loops(c.model, printed, c.observers)));
    return files;
}

}  // namespace ctrlgen
