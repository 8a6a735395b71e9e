#include "generated_numbers.hpp"

#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/double_range.hpp"

#include <fmt/format.h>

#include <cmath>
#include <unordered_set>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Judges expressions: their exponents made of parameters, at the parameters'
// values; their numbers as printed (folded parameters replaced by their
// values) and, when one is outside double, again with every parameter a
// symbol, to tell a number the spec's expressions make from one that folding
// makes.
class NumberJudge {
public:
    // `values`: the parameters' values the exponents are judged at (the spec's, or eval's --set).
    NumberJudge(const Model& model, GiNaC::lst values, std::string given = "")
        : model_(model), values_(std::move(values)), given_(std::move(given)), as_printed_(folded(model, nullptr)), unfolded_({}) {}

    // `what` names the expression ("[[state]] `x2`: key `rate`"), `where` its line.
    void judge(const ex& e, const Location& where, const std::string& what) {
        judge_exponents(e, where, what);
        judge_numbers(e, where, what);
    }

    void judge_numbers(const ex& e, const Location& where, const std::string& what) {
        const auto bad = as_printed_.outside(e);
        if (!bad) return;
        if (!unfolded_.outside(e)) blame_folded(e, what);
        throw SpecError(where, what + ": the number " + number_text(bad->number) + " " + bad->why +
                                   ": every number of the generated code is a double (rescale the spec's units)");
    }

    // An exponent made of parameters (10^m) whose value is beyond
    // kMaxPrintedExponent: the analyses compute with the parameters' exact
    // values, and GiNaC computes 10^(10^154) exactly, which does not end.
    // (The reader bounds the exponents a spec writes as numbers.) Each node
    // once, definitions' expressions included.
    void judge_exponents(const ex& e, const Location& where, const std::string& what) {
        std::vector<ex> open{e};
        while (!open.empty()) {
            const ex x = open.back();
            open.pop_back();
            if (!seen_.insert(&ex_to<basic>(x)).second) continue;
            alive_.push_back(x);
            for (size_t i = 0; i < x.nops(); ++i) open.push_back(x.op(i));
            if (!is_a<power>(x) || is_a<numeric>(x.op(1)) || !parameters_only(x.op(1))) continue;
            double value = 0;
            try {
                value = to_double(x.op(1), values_);
            } catch (const std::exception&) {
                continue;  // undefined there: the reader's check says so
            }
            if (std::isfinite(value) && std::fabs(value) <= static_cast<double>(kMaxPrintedExponent)) continue;
            throw SpecError(where, fmt::format("{}: the exponent `{}` is {} with the parameters' values{}: at most {} in "
                                               "magnitude (the derivation computes powers with the parameters' exact values)",
                                               what, to_text(x.op(1)), value, given_, kMaxPrintedExponent));
        }
    }

private:
    bool parameters_only(const ex& e) const {
        for (const State& x : model_.states)
            if (e.has(x.symbol)) return false;
        for (const Variable& v : model_.inputs)
            if (e.has(v.symbol)) return false;
        for (const Variable& v : model_.disturbances)
            if (e.has(v.symbol)) return false;
        return true;
    }

    static exmap folded(const Model& model, const Parameter* only) {
        exmap values;
        for (const Parameter& p : model.parameters)
            if (p.fold && (!only || only == &p)) values[p.symbol] = exact_decimal(p.value);  // as the emitter folds it
        return values;
    }

    // The folded parameter that, folded alone, takes a number of `e` out of
    // double's range (the first in the spec's order); else the first that
    // `e` uses, with the others: a product of several folded values.
    void blame_folded(const ex& e, const std::string& what) const {
        const Parameter* first = nullptr;
        std::string others;
        for (const Parameter& p : model_.parameters) {
            if (!p.fold || !e.has(p.symbol)) continue;
            PrintedNumbers alone(folded(model_, &p));
            if (const auto bad = alone.outside(e)) fail(p, *bad, what, "");
            if (!first) first = &p;
            else others += (others.empty() ? "" : ", ") + ("`" + p.name + "`");
        }
        if (!first) return;
        const auto bad = PrintedNumbers(folded(model_, nullptr)).outside(e);
        fail(*first, *bad, what, others.empty() ? "" : " with " + others + " folded too");
    }

    [[noreturn]] static void fail(const Parameter& p, const OutsideDouble& bad, const std::string& what, const std::string& with) {
        throw SpecError(p.where, fmt::format("parameter `{}` (fold = true, value {}): folded into {}{}, it makes the number {}, "
                                             "which {}: do not fold it, or rescale the spec's units (every number of the "
                                             "generated code is a double)",
                                             p.name, p.value, what, with, number_text(bad.number), bad.why));
    }

    const Model& model_;
    GiNaC::lst values_;
    std::string given_;
    PrintedNumbers as_printed_, unfolded_;
    std::unordered_set<const basic*> seen_;
    std::vector<ex> alive_;  // keeps the nodes in seen_ from being freed and their addresses reused
};

Location or_table(const Location& key, const Location& table) { return key.line > 0 ? key : table; }

// `visit(expression, where, what)` for the model's own expressions:
// definitions, intermediates, each state's rate, f and g, the outputs.
template <class Visit>
void visit_model_expressions(const Model& model, Visit visit) {
    for (const Definition& d : model.definitions) visit(definition_expression(d), d.where, "[definitions] `" + d.name + "`");
    for (const Definition& d : model.intermediates) visit(definition_expression(d), d.where, "the intermediate `" + d.name + "`");
    for (unsigned i = 0; i < model.states.size(); ++i) {
        const State& x = model.states[i];
        const Location at = or_table(x.rate_where, x.where);
        const std::string what = "[[state]] `" + x.name + "`: key `rate`";
        visit(model.rate(i, 0), at, what);
        visit(model.f(i, 0), at, what + " (its drift f)");
        for (unsigned j = 0; j < model.inputs.size(); ++j)
            visit(model.g(i, j), at, what + " (its factor of the input `" + model.inputs[j].name + "`)");
    }
    for (const Output& o : model.outputs) visit(o.expr, or_table(o.expr_where, o.where), "[[output]] `" + o.name + "`: key `expr`");
}

}  // namespace

void check_model_numbers(const Model& model) {
    NumberJudge judge(model, model.parameter_values());
    visit_model_expressions(model, [&](const ex& e, const Location& where, const std::string& what) { judge.judge(e, where, what); });
    const unsigned n = static_cast<unsigned>(model.states.size());
    // The Jacobians model.hpp prints (state_jacobian(), output_jacobian()):
    // a derivative multiplies numbers (d/dx of 1e200 sin(1e200 x)).
    const lst x = model.state_symbols();
    matrix rates(n, 1), outputs(static_cast<unsigned>(model.outputs.size()), 1);
    for (unsigned i = 0; i < n; ++i) rates(i, 0) = model.rate(i, 0);
    for (unsigned k = 0; k < model.outputs.size(); ++k) outputs(k, 0) = model.outputs[k].expr;
    const matrix A = jacobian(rates, x), C = jacobian(outputs, x);
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < n; ++j)
            judge.judge(A(i, j), or_table(model.states[i].rate_where, model.states[i].where),
                        "[[state]] `" + model.states[i].name + "`: key `rate`: its derivative by `" + model.states[j].name +
                            "` (model.hpp's state_jacobian())");
    for (unsigned k = 0; k < model.outputs.size(); ++k)
        for (unsigned j = 0; j < n; ++j)
            judge.judge(C(k, j), or_table(model.outputs[k].expr_where, model.outputs[k].where),
                        "[[output]] `" + model.outputs[k].name + "`: key `expr`: its derivative by `" + model.states[j].name +
                            "` (model.hpp's output_jacobian())");
}

void check_parameter_exponents(const Model& model, const GiNaC::lst& values, const std::string& given) {
    NumberJudge judge(model, values, given);
    visit_model_expressions(model, [&](const ex& e, const Location& where, const std::string& what) {
        judge.judge_exponents(e, where, what);
    });
}

void check_law_numbers(const Model& model, const ControllerRequest& request, const Law& law) {
    NumberJudge judge(model, model.parameter_values());
    const std::string who = "[[controller]] `" + request.name + "` (method " + request.method + ")";
    for (const Signal& s : law.signals) judge.judge(s.expr, request.where, who + ": its signal `" + s.name + "`");
    for (const ControllerState& z : law.states)
        judge.judge(z.derivative, request.where, who + ": the derivative of its state `" + z.name + "`");
    for (const Decision& d : law.decisions)
        for (const auto& clause : d.clauses)
            for (const ex& relation : clause) judge.judge(relation, request.where, who + ": its decision `" + d.name + "`");
    for (const Mode& m : law.modes) {
        for (const ex& guard : m.guards) judge.judge(guard, request.where, who + ": a guard of its mode `" + m.name + "`");
        for (size_t j = 0; j < m.outputs.size(); ++j)
            judge.judge(m.outputs[j], request.where,
                        who + ": its mode `" + m.name + "`'s value of `" + (j < law.plant_inputs.size() ? law.plant_inputs[j] : "?") + "`");
    }
    for (const auto& range : law.input_ranges)
        if (range) {
            judge.judge(range->low, request.where, who + ": an input's lower limit");
            judge.judge(range->high, request.where, who + ": an input's upper limit");
        }
}

}  // namespace ctrlgen
