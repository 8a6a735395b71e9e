#include "emit/cpp_emitter.hpp"

#include "analysis/lie.hpp"

#include "emit/cpp_block.hpp"
#include "lower/lower.hpp"
#include "print/cpp_header.hpp"
#include "lower/expression_graph.hpp"
#include "emit/layout.hpp"
#include "emit/sha256.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/connected_groups.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <deque>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>

namespace ctrlgen {

using namespace GiNaC;

namespace {

std::string shortest(double v) { return fmt::format("{}", v); }

std::string doc_comment(const std::string& unit, const std::string& doc) {
    std::string s;
    if (!doc.empty()) s += doc;
    if (!unit.empty()) s += (s.empty() ? "[" : " [") + unit + "]";
    return s.empty() ? "" : "  // " + comment_safe(s);
}

// A field's line with its doc comment (from doc_comment) after it, or, when
// that would pass the line width, the comment on lines of its own above it.
std::string field(const std::string& indent, const std::string& declaration, const std::string& doc) {
    // Without a doc a declaration longer than the line (a 300-character name) stays one line.
    if (doc.empty() || indent.size() + declaration.size() + doc.size() <= kLineWidth) return indent + declaration + doc + "\n";
    return comment(indent, doc.substr(5)) + indent + declaration + "\n";
}

// Symbols of the model as the generated functions name them.
std::map<std::string, std::string> model_access(const Model& model) {
    std::map<std::string, std::string> a;
    for (const Parameter& p : model.parameters)
        if (!p.fold) a[p.name] = "p." + p.name;
    for (size_t i = 0; i < model.states.size(); ++i) a[model.states[i].name] = fmt::format("x[{}]", i);
    for (size_t i = 0; i < model.inputs.size(); ++i) a[model.inputs[i].name] = fmt::format("u[{}]", i);
    for (size_t i = 0; i < model.disturbances.size(); ++i) a[model.disturbances[i].name] = fmt::format("d[{}]", i);
    return a;
}

// The symbols that do not change within a call: the model's parameters.
std::set<std::string> model_parameters(const Model& model) {
    std::set<std::string> names;
    for (const Parameter& p : model.parameters) names.insert(p.name);
    return names;
}

// The parameters the spec folds into the code, as exact constants.
lst folded_constants(const Model& model) {
    lst constants;
    for (const Parameter& p : model.parameters)
        if (p.fold) constants.append(p.symbol == exact_decimal(p.value));
    return constants;
}

struct Assignment {
    std::string target;
    ex value;
};

// The spec's value of every parameter (and, for a law, gain), by name: what
// the float-range check evaluates the parameter-only subexpressions at.
std::map<std::string, double> spec_values(const Model& model, const Law* law = nullptr) {
    std::map<std::string, double> values;
    for (const Parameter& p : model.parameters) values[p.name] = p.value;
    if (law)
        for (const LawParameter& p : law->parameters) values[p.name] = p.value;
    return values;
}

// A function body's refusal to be instantiated in float, when a coefficient
// it computes from the parameters would overflow or underflow there: a
// compile-time error that says which one, instead of an inf or a 0 at run time.
std::string float_guard(const std::vector<std::string>& outside, const std::string& what) {
    if (outside.empty()) return "";
    std::string list;
    for (size_t i = 0; i < outside.size() && i < 3; ++i) list += (i ? "; " : "") + outside[i];
    if (outside.size() > 3) list += fmt::format("; and {} more", outside.size() - 3);
    for (char& ch : list)
        if (ch == '"' || ch == '\\') ch = '\'';
    return "    static_assert(sizeof(Scalar) > sizeof(float), \"" + what + ": at the spec's parameters " + list +
           ", outside float's range (1.2e-38 to 3.4e38): instantiate with double, or rescale the spec's units\");\n";
}

// Statements computing every target, temporaries shared; `outside` receives
// what a float cannot hold of their parameter-only parts at `values`.
std::string assignments(const std::map<std::string, std::string>& access, const lst& constants,
                        const std::set<std::string>& parameters, const std::vector<Assignment>& targets,
                        const std::string& indent, const std::map<std::string, double>& values = {},
                        std::vector<std::string>* outside = nullptr, int* operations = nullptr,
                        CoefficientSet* coefficients = nullptr) {
    ExpressionGraph graph(access, constants, parameters);
    std::vector<int> roots;
    for (const Assignment& a : targets) roots.push_back(graph.add(a.value));
    CppBlock block(graph, indent);
    block.use_coefficients(coefficients);
    block.plan(roots);
    std::string body;
    for (size_t i = 0; i < targets.size(); ++i) {
        const std::string text = block.expression(roots[i]);
        body += block.take_lines();
        body += statement(indent, targets[i].target + " = ", text, ";");
    }
    if (outside) *outside = graph.outside_float_range(values);
    if (operations) *operations = block.operations();
    if (coefficients) coefficients->finish(graph);
    return body;
}

// `static_cast<void>(name);` for each argument the body does not use.
std::string unused(const std::string& body, const std::vector<std::pair<std::string, std::string>>& arguments,
                   const std::string& indent) {
    std::string s;
    for (const auto& [name, marker] : arguments)
        if (body.find(marker) == std::string::npos) s += indent + "static_cast<void>(" + name + ");\n";
    return s;
}

}  // namespace

std::string spec_identity(const Model& model) { return lower::spec_identity(model); }

std::string generated_banner(const Model& model) { return cpp_banner(spec_identity(model)); }

std::string model_header(const Model& model) { return cpp_model_header(lower::lower_model(model)); }

namespace {

std::string conjunction(const std::vector<std::string>& relations) {
    if (relations.size() == 1) return relations[0];
    std::string s;
    for (const auto& r : relations) s += (s.empty() ? "(" : " && (") + r + ")";
    return s;
}

// Every signal as its expression in the law's inputs (signals use earlier
// ones): the controller's rates, their linearity and the fault test are read
// through them.
lst signal_expressions(const Law& law) {
    lst signals;
    for (const Signal& sig : law.signals) signals.append(sig.symbol == sig.expr.subs(signals));
    return signals;
}

// The same for a control period's step: a held signal stays itself (its
// value at the start of the period, out.<name>), as the applied inputs do.
lst step_signal_expressions(const Law& law) {
    lst signals;
    for (const Signal& sig : law.signals)
        if (!sig.held) signals.append(sig.symbol == sig.expr.subs(signals));
    return signals;
}

// The measurements a NaN could hide in: a finite u computed from a NaN
// measurement. Arithmetic carries a NaN into u, which the fault test sees;
// a comparison does not (it is false), nor do sign() and side() (0 and 1).
// So: a measurement the mode's choice reads (guards, decisions) that some
// mode's inputs do not use, and a measurement under a sign() or side().
// Only those are tested with u, so that a law without branches pays for u.
std::vector<std::string> maskable_measurements(const Law& law, const std::string& measured) {
    const lst signals = signal_expressions(law);
    auto expanded = [&](const ex& e) { return e.subs(signals); };
    std::vector<ex> choice, uses;
    for (const Decision& d : law.decisions)
        for (const auto& clause : d.clauses)
            for (const ex& r : clause) choice.push_back(expanded(r));
    for (const Mode& m : law.modes) {
        for (const ex& g : m.guards) choice.push_back(expanded(g));
        ex all = 0;
        for (const ex& u : m.outputs) all += expanded(u);
        uses.push_back(all);
    }
    // The arguments of sign(), side() and project() (which stops an infinite rate at a bound).
    std::vector<ex> masking;
    for (const ex& u : uses)
        for (const_preorder_iterator it = u.preorder_begin(); it != u.preorder_end(); ++it) {
            if (!is_a<function>(*it)) continue;
            const std::string name = ex_to<function>(*it).get_name();
            if (name == "sign" || name == "side" || name == "project")
                for (size_t k = 0; k < it->nops(); ++k) masking.push_back(it->op(k));
        }
    std::vector<std::string> out;
    for (size_t i = 0; i < law.measurements.size(); ++i) {
        const ex& y = law.measurements[i].symbol;
        bool chosen_by = false, unused_somewhere = false, masked = false;
        for (const ex& c : choice) chosen_by = chosen_by || c.has(y);
        for (const ex& u : uses) unused_somewhere = unused_somewhere || !u.has(y);
        for (const ex& a : masking) masked = masked || a.has(y);
        if ((chosen_by && unused_somewhere) || masked) out.push_back(fmt::format("{}[{}]", measured, i));
    }
    return out;
}

// The statements of a controller's evaluate: signals, decisions, then each
// mode in its own branch, so that a mode's divisions are evaluated only where
// its guard allows them.
class ControllerBody {
public:
    // With `signals` false, the signals are computed where the modes need
    // them but not stored: the body of control(), which returns u and the mode.
    ControllerBody(const Model& model, const Law& law, std::map<std::string, std::string> access)
        : law_(law), graph_(std::move(access), folded_constants(model), parameters(model, law)),
          fault_test_(fault_test(law)) {
        // Signals outside the Output are names for their expressions only.
        for (const Signal& sig : law.signals)
            if (!sig.in_output) inline_.append(sig.symbol == sig.expr.subs(inline_));
        std::vector<ex> all;
        for (const Signal& sig : law.signals)
            if (sig.in_output) all.push_back(substituted(sig.expr));
        for (const Mode& m : law.modes) {
            for (const ex& u : m.outputs) all.push_back(substituted(u));
            for (const ex& g : m.guards) all.push_back(substituted(g));
        }
        graph_.will_add(all);
    }

    // The body of evaluate() (signals stored) or of control() (`signals`
    // false); both from the one graph, which keeps every expression it printed.
    // With `coefficients`, the parameter-only coefficients are read from k
    // (the overloads that take a Coefficients).
    std::string statements(bool signals, CoefficientSet* coefficients = nullptr) {
        signals_ = signals;
        counter_ = 0;
        operations_ = 0;
        top_ = std::make_unique<CppBlock>(graph_, indent_, nullptr, &counter_);
        top_->use_coefficients(coefficients);
        std::vector<int> common;
        std::vector<const Signal*> reported;
        const std::set<std::string> needed = signals_needed();
        for (const Signal& sig : law_.signals)
            if (sig.in_output && (signals_ || needed.count(sig.name))) {
                reported.push_back(&sig);
                common.push_back(node(sig.expr));
            }
        for (size_t i = 0; i + 1 < law_.modes.size(); ++i)
            for (const ex& g : law_.modes[i].guards)
                if (!special(g)) common.push_back(node(g));
        const std::vector<std::vector<size_t>> groups = signals_ ? std::vector<std::vector<size_t>>{} : independent_inputs();
        std::vector<int> planned = common;
        if (groups.size() > 1)  // the inputs are printed in this block, with the signals
            for (const ex& u : law_.modes.back().outputs) planned.push_back(node(u));
        top_->plan(planned);
        std::set<std::string> later;
        for (const Signal& sig : law_.signals) later.insert(sig.name);
        top_->print_later(later);
        std::string body;
        auto print_signal = [&](size_t i) {
            const std::string text = top_->expression(common[i]);
            body += top_->take_lines();
            body += statement(indent_, "const Scalar " + reported[i]->name + " = ", text, ";");
            top_->printed(reported[i]->name);
            if (signals_ || reported[i]->held) body += indent_ + "out." + reported[i]->name + " = " + reported[i]->name + ";\n";
        };
        if (groups.size() > 1) {
            // Inputs that share no signal (the x and the y bearings' coils of
            // amb_voltage4) computed one group after the other, each group's
            // signals and then its inputs: what one group keeps for its
            // inputs is not live while the other's is computed.
            const Mode& mode = law_.modes.back();
            if (!mode.doc.empty()) body += indent_ + "// " + mode.name + ": " + mode.doc + "\n";
            body += indent_ + "out.mode = Mode::" + mode.name + ";\n";
            std::vector<bool> printed(reported.size(), false);
            for (const std::vector<size_t>& inputs : groups) {
                const std::set<std::string> uses = signals_used_by(inputs);
                std::vector<size_t> signals;  // the group's, not printed by a group before
                for (size_t i = 0; i < reported.size(); ++i)
                    if (!printed[i] && uses.count(reported[i]->name)) signals.push_back(i), printed[i] = true;
                std::vector<int> roots;  // what this group prints: its reciprocals pair among themselves
                for (size_t i : signals) roots.push_back(common[i]);
                for (size_t j : inputs) roots.push_back(node(mode.outputs[j]));
                top_->pair_within(roots);
                for (size_t i : signals) print_signal(i);
                for (size_t j : inputs) {
                    const std::string text = top_->expression(node(mode.outputs[j]));
                    body += top_->take_lines();
                    body += statement(indent_, fmt::format("out.u[{}] = ", j), text, ";");
                }
            }
            for (size_t i = 0; i < reported.size(); ++i)  // held signals no input reads
                if (!printed[i]) print_signal(i);
            operations_ += top_->operations();
            return body + mode_end(law_.modes.size() - 1, indent_);
        }
        for (size_t i = 0; i < reported.size(); ++i) print_signal(i);
        for (const Decision& d : law_.decisions) body += decision(d);
        for (size_t i = 0; i < law_.modes.size(); ++i) body += mode(i);
        operations_ += top_->operations();
        return body;
    }

    // The signals the inputs `inputs` of the only mode use, directly or
    // through other signals.
    std::set<std::string> signals_used_by(const std::vector<size_t>& inputs) const {
        std::map<std::string, const Signal*> by_name;
        for (const Signal& sig : law_.signals) by_name[sig.name] = &sig;
        std::set<std::string> used;
        std::vector<ex> pending;
        for (size_t j : inputs) pending.push_back(law_.modes.back().outputs[j]);
        while (!pending.empty()) {
            const ex e = pending.back();
            pending.pop_back();
            for (const ex& x : symbols_of(e)) {
                const auto it = by_name.find(ex_to<symbol>(x).get_name());
                if (it != by_name.end() && used.insert(it->first).second) pending.push_back(it->second->expr);
            }
        }
        return used;
    }

    // The inputs of a law with one mode (no guards, no decisions) in groups
    // that share no signal, each group in input order, the groups by their
    // first input; one group where they all share.
    std::vector<std::vector<size_t>> independent_inputs() const {
        if (law_.modes.size() != 1 || !law_.decisions.empty() || law_.remembers_mode) return {};
        const size_t n = law_.modes.back().outputs.size();
        std::vector<std::set<std::string>> uses(n);
        for (size_t j = 0; j < n; ++j) uses[j] = signals_used_by({j});
        return connected_groups(n, [&](size_t a, size_t b) {
            for (const std::string& name : uses[a])
                if (uses[b].count(name)) return true;
            return false;
        });
    }

    // Arithmetic operations and calls the statements print, every branch counted.
    int operations() const { return operations_; }

    // Prints the coefficients the bodies with `coefficients` read (CoefficientSet::finish).
    void finish(CoefficientSet& coefficients) const { coefficients.finish(graph_); }

    std::vector<std::string> outside_float_range(const std::map<std::string, double>& values) const {
        return graph_.outside_float_range(values);
    }

private:
    // The graph's node of a law expression (signals outside the Output
    // replaced by their expressions), each expression added once for both bodies.
    int node(const ex& e) {
        const auto known = nodes_.find(&ex_to<basic>(e));
        if (known != nodes_.end()) return known->second;
        const int id = graph_.add(substituted(e));
        nodes_.emplace(&ex_to<basic>(e), id);
        return id;
    }

    // A law expression with the signals outside the Output replaced, made once.
    const ex& substituted(const ex& e) {
        const auto known = substituted_.find(&ex_to<basic>(e));
        if (known != substituted_.end()) return known->second;
        return substituted_.emplace(&ex_to<basic>(e), e.subs(inline_)).first->second;
    }

    // The signals the modes, their guards and the decisions use, directly or
    // through other signals: what control() computes of them.
    std::set<std::string> signals_needed() const {
        std::vector<ex> uses;
        for (const Mode& m : law_.modes) {
            uses.insert(uses.end(), m.outputs.begin(), m.outputs.end());
            uses.insert(uses.end(), m.guards.begin(), m.guards.end());
        }
        for (const Decision& d : law_.decisions)
            for (const auto& clause : d.clauses) uses.insert(uses.end(), clause.begin(), clause.end());
        std::map<std::string, const Signal*> by_name;
        for (const Signal& sig : law_.signals) by_name[sig.name] = &sig;
        std::set<std::string> needed;
        for (const Signal& sig : law_.signals)
            if (sig.held && needed.insert(sig.name).second) uses.push_back(sig.expr);  // control() returns them
        std::vector<ex> pending = uses;
        while (!pending.empty()) {
            const ex e = pending.back();
            pending.pop_back();
            for (const ex& x : symbols_of(e)) {
                const auto it = by_name.find(ex_to<symbol>(x).get_name());
                if (it != by_name.end() && needed.insert(it->first).second) pending.push_back(it->second->expr);
            }
        }
        return needed;
    }

    static std::set<std::string> parameters(const Model& model, const Law& law) {
        std::set<std::string> names = model_parameters(model);
        for (const LawParameter& p : law.parameters) names.insert(p.name);
        return names;
    }

    // The text of a relation the graph does not print: a decision tested
    // (`is_true`), or the previous mode compared with a mode's index.
    std::optional<std::string> special(const ex& relation) const {
        if (!is_a<relational>(relation)) return std::nullopt;
        const ex lhs = relation.op(0), rhs = relation.op(1);
        for (const Decision& d : law_.decisions)
            if (relation.is_equal(is_true(d))) return d.name;
        if (law_.remembers_mode && lhs.is_equal(law_.previous_mode) && rhs.info(info_flags::nonnegint) &&
            ex_to<numeric>(rhs).to_long() < static_cast<long>(law_.modes.size())) {
            return "memory.mode " + to_term(relation).name + " Mode::" +
                   law_.modes[static_cast<size_t>(ex_to<numeric>(rhs).to_long())].name;
        }
        return std::nullopt;
    }

    // `bool name = false;`, then each clause: its relations in order, each
    // evaluated only when those before it hold; the temporaries a relation
    // needs are computed inside the branch where it is evaluated.
    std::string decision(const Decision& d) {
        std::string out;
        bool declared = false;  // by the first clause, when it needs no branch
        for (size_t c = 0; c < d.clauses.size(); ++c) {
            std::string indent = indent_;
            std::vector<std::string> pending;
            if (c > 0) pending.push_back("!" + d.name);
            std::deque<CppBlock> blocks;
            const CppBlock* parent = top_.get();
            int open = 0;
            for (const ex& r : d.clauses[c]) {
                if (const auto text = special(r)) {
                    pending.push_back(*text);
                    continue;
                }
                const int id = node(r);
                const std::string inner = pending.empty() ? indent : indent + "    ";
                CppBlock& block = blocks.emplace_back(graph_, inner, parent, &counter_);
                block.plan({id});
                const std::string text = block.expression(id);
                const std::string lines = block.take_lines();
                if (!lines.empty() && !pending.empty()) {
                    out += statement(indent, "if (", conjunction(pending), ") {");
                    indent = inner;
                    pending.clear();
                    ++open;
                }
                out += lines;
                operations_ += block.operations();
                parent = &block;
                pending.push_back(text);
            }
            if (c == 0 && open == 0) {
                out += statement(indent, "bool " + d.name + " = ", conjunction(pending), ";");
                declared = true;
                continue;
            }
            out += statement(indent, "if (", conjunction(pending), ") " + d.name + " = true;");
            for (; open > 0; --open) {
                indent.resize(indent.size() - 4);
                out += indent + "}\n";
            }
        }
        return indent_ + "// " + d.name + ": " + d.doc + "\n" + (declared ? "" : indent_ + "bool " + d.name + " = false;\n") + out;
    }

    std::string mode(size_t i) {
        const Mode& mode = law_.modes[i];
        const bool last = i + 1 == law_.modes.size();
        const std::string branch_indent = last ? indent_ : indent_ + "    ";
        std::string body;
        if (!last) {
            std::vector<std::string> guard;
            for (const ex& g : mode.guards) {
                const auto text = special(g);
                guard.push_back(text ? *text : top_->expression(node(g)));
            }
            body += top_->take_lines();
            body += statement(indent_, "if (", conjunction(guard), ") {" + (mode.doc.empty() ? "" : "  // " + mode.doc));
        } else if (!mode.doc.empty()) {
            body += indent_ + "// " + mode.name + ": " + mode.doc + "\n";
        }
        CppBlock branch(graph_, branch_indent, top_.get(), &counter_);
        std::vector<int> roots;
        for (const ex& e : mode.outputs) roots.push_back(node(e));
        branch.plan(roots);
        body += branch_indent + "out.mode = Mode::" + mode.name + ";\n";
        for (size_t j = 0; j < roots.size(); ++j) {
            const std::string text = branch.expression(roots[j]);
            body += branch.take_lines();
            body += statement(branch_indent, fmt::format("out.u[{}] = ", j), text, ";");
        }
        operations_ += branch.operations();
        // A measurement that is not finite (a sensor fault) or an input that
        // is not (a division at a singular point, a NaN parameter) is a fault,
        // and a fault leaves the memory as it was: tested once, at the end,
        // before the mode is remembered (nothing before has an effect).
        body += mode_end(i, branch_indent);
        if (!last) body += indent_ + "}\n";
        return body;
    }

    // A mode's statements after its inputs: the fault test, the limits, the return.
    std::string mode_end(size_t i, const std::string& branch_indent) {
        const Mode& mode = law_.modes[i];
        std::string body = branch_indent + "if (!" + fault_test_ + ") {\n" + branch_indent + "    fault(out);\n" + branch_indent +
                           "    return out;\n" + branch_indent + "}\n";
        body += saturation(mode, branch_indent);
        if (law_.remembers_mode) body += branch_indent + "memory.mode = Mode::" + mode.name + ";\n";
        body += branch_indent + "return out;\n";
        return body;
    }

    // Each input with a range clamped to it (after the fault test: a NaN is
    // a fault, not a saturation); the mode says when one was.
    std::string saturation(const Mode& mode, const std::string& indent) {
        std::vector<std::string> limits;
        for (size_t j = 0; j < law_.input_ranges.size(); ++j)
            if (const auto& range = law_.input_ranges[j])
                limits.push_back(fmt::format("ctrlgen::limit(out.u[{}], c.{}, c.{})", j, ex_to<symbol>(range->low).get_name(),
                                             ex_to<symbol>(range->high).get_name()));
        if (limits.empty()) return "";
        operations_ += 2 * static_cast<int>(limits.size());
        std::string any;
        for (const std::string& l : limits) any += (any.empty() ? "" : " | ") + l;
        return statement(indent, "if (", any, ") out.mode = Mode::" + mode.name + "_saturated;");
    }

    // ctrlgen::all_finite(out.u, the measurements a NaN could hide in).
    static std::string fault_test(const Law& law) {
        std::string test = "ctrlgen::all_finite(out.u";
        for (const std::string& y : maskable_measurements(law, law.reads_outputs ? "y" : "x")) test += ", " + y;
        // A held signal drives the states in step(): not finite, it is a fault, as an input is.
        for (const Signal& sig : law.signals)
            if (sig.held) test += ", out." + sig.name;
        return test + ")";
    }

    const Law& law_;
    bool signals_ = true;
    int operations_ = 0;
    const std::string indent_ = "    ";
    int counter_ = 0;
    ExpressionGraph graph_;
    const std::string fault_test_;
    std::unique_ptr<CppBlock> top_;
    std::map<const basic*, int> nodes_;  // keys: the law's own expressions, which outlive this
    std::map<const basic*, ex> substituted_;
    lst inline_;
};

}  // namespace

namespace {

bool saturates(const Law& law) {
    for (const auto& range : law.input_ranges)
        if (range) return true;
    return false;
}

// The modes of the generated Mode, in order: the law's, then (with input
// ranges) each of them saturated; `fault` follows.
std::vector<std::string> mode_names(const Law& law) {
    std::vector<std::string> names;
    for (const Mode& m : law.modes) names.push_back(m.name);
    if (saturates(law))
        for (const Mode& m : law.modes) names.push_back(m.name + "_saturated");
    return names;
}

// The modes with an input at its limit, in which the integrating states hold.
std::vector<std::string> limited_modes(const Law& law) {
    std::vector<std::string> names;
    for (const Mode& m : law.modes)
        if (m.limited) names.push_back(m.name);
    if (saturates(law))
        for (const Mode& m : law.modes) names.push_back(m.name + "_saturated");
    return names;
}

// The C++ names of what a law reads: its measurements (x[i], or y[i] for
// output feedback) and its states (`states` + ".name", or z[i]).
void law_access(const Law& law, std::map<std::string, std::string>& access, const std::string& states) {
    for (size_t i = 0; i < law.measurements.size(); ++i)
        access[law.measurements[i].name] = fmt::format("{}[{}]", law.reads_outputs ? "y" : "x", i);
    for (size_t i = 0; i < law.states.size(); ++i)
        access[law.states[i].name] = states.empty() ? fmt::format("z[{}]", i) : states + "." + law.states[i].name;
}

// `template <typename Scalar>\ninline Result<Scalar> name(const Params<Scalar>& p, const Gains<Scalar>& c,`
// then `parameters` (comma-separated; commas inside <> belong to a type) on
// continuation lines of at most kLineWidth columns, and `) noexcept {`.
constexpr const char* kParamsAndGains = "const Params<Scalar>& p, const Gains<Scalar>& c";
constexpr const char* kCoefficientsLead = "const Coefficients<Scalar>& k";

std::string signature(const std::string& result, const std::string& name, const std::string& parameters,
                      const std::string& lead = kParamsAndGains) {
    std::vector<std::string> each;
    int depth = 0;
    std::string current;
    for (size_t i = 0; i < parameters.size(); ++i) {
        const char ch = parameters[i];
        depth += ch == '<' ? 1 : ch == '>' ? -1 : 0;
        if (ch == ',' && depth == 0) {
            each.push_back(current);
            current.clear();
            if (i + 1 < parameters.size() && parameters[i + 1] == ' ') ++i;
            continue;
        }
        current += ch;
    }
    each.push_back(current + ") noexcept {");
    const std::string indent(32, ' ');
    std::string s = "template <typename Scalar>\ninline " + result + "<Scalar> " + name + "(" + lead + ",\n";
    std::string line = indent;
    for (size_t i = 0; i < each.size(); ++i) {
        const std::string piece = each[i] + (i + 1 < each.size() ? "," : "");
        if (line.size() > indent.size() && line.size() + 1 + piece.size() > kLineWidth) {
            s += line + "\n";
            line = indent;
        }
        line += (line.size() > indent.size() ? " " : "") + piece;
    }
    return s + line + "\n";
}

// The C++ names of a tracking law's references: r.<output>[k].
void reference_access(const Law& law, std::map<std::string, std::string>& access) {
    for (const Reference& ref : law.references)
        for (size_t k = 0; k < ref.derivatives.size(); ++k) access[ref.derivatives[k].get_name()] = fmt::format("r.{}[{}]", ref.output, k);
}

// A law whose states obey z' = A z + B w with numbers A, B and w the
// measurements and inputs they read: their step is exact (a zero-order hold),
// not a Runge-Kutta approximation. The inputs w, by name, in the order the
// measurements, the law's outputs and then its references come.
//
// The states split into blocks that advance independently: the connected
// components of A's graph (z_i and z_j in one block when A_ij or A_ji is not
// 0), each with the inputs its rows of B read. e^(A h) is block diagonal
// then, and each block's Ad, Bd are the exact discretisation of its own A and
// B: prepare() computes them block by block, and step() prints each block's
// update with its structurally nonzero products only (Ad_ij is 0 for every h
// unless z_j reaches z_i along A's graph, Bd_ik unless a state w_k drives does).
// Blocks with equal A and B (the same K(s) in several loops) share one Ad, Bd:
// computed once, and loaded once in a step.
struct LinearBlock {
    std::vector<size_t> states;  // indices into the law's states, in its order
    std::vector<size_t> inputs;  // indices into LinearStates::inputs, in their order
    std::vector<std::vector<numeric>> A, B;
    std::vector<std::vector<bool>> Ad_nonzero, Bd_nonzero;
    std::string Ad, Bd;  // the Memory fields: hold_Ad, hold_Bd, numbered when there are several
    int same_as = -1;    // an earlier block with the same A and B, whose Ad, Bd it uses
};

struct LinearStates {
    std::vector<std::string> inputs;  // C++ text of each w_j
    std::vector<std::vector<numeric>> A, B;
    std::vector<LinearBlock> blocks;  // in the order of their first states
};

// The blocks of linear.A and linear.B, as LinearBlock says.
std::vector<LinearBlock> linear_blocks(const LinearStates& linear) {
    const size_t n = linear.A.size(), m = linear.inputs.size();
    std::vector<LinearBlock> blocks;
    for (std::vector<size_t>& states : connected_groups(n, [&](size_t i, size_t j) { return !linear.A[i][j].is_zero(); })) {
        blocks.emplace_back();
        blocks.back().states = std::move(states);
    }
    for (size_t b = 0; b < blocks.size(); ++b) {
        LinearBlock& block = blocks[b];
        const size_t size = block.states.size();
        for (size_t k = 0; k < m; ++k) {
            bool reads = false;
            for (size_t i : block.states) reads = reads || !linear.B[i][k].is_zero();
            if (reads) block.inputs.push_back(k);
        }
        for (size_t i : block.states) {
            block.A.emplace_back();
            for (size_t j : block.states) block.A.back().push_back(linear.A[i][j]);
            block.B.emplace_back();
            for (size_t k : block.inputs) block.B.back().push_back(linear.B[i][k]);
        }
        // reach[i][j]: z_j reaches z_i (a path j -> i in A's graph, or i = j).
        std::vector<std::vector<bool>> reach(size, std::vector<bool>(size, false));
        for (size_t i = 0; i < size; ++i)
            for (size_t j = 0; j < size; ++j) reach[i][j] = i == j || !block.A[i][j].is_zero();
        for (size_t l = 0; l < size; ++l)
            for (size_t i = 0; i < size; ++i)
                for (size_t j = 0; j < size; ++j) reach[i][j] = reach[i][j] || (reach[i][l] && reach[l][j]);
        block.Ad_nonzero = reach;
        block.Bd_nonzero.assign(size, std::vector<bool>(block.inputs.size(), false));
        for (size_t i = 0; i < size; ++i)
            for (size_t k = 0; k < block.inputs.size(); ++k)
                for (size_t l = 0; l < size; ++l)
                    if (reach[i][l] && !block.B[l][k].is_zero()) block.Bd_nonzero[i][k] = true;
        for (size_t e = 0; e < b && block.same_as < 0; ++e) {
            const LinearBlock& earlier = blocks[e];
            if (earlier.A.size() != size || earlier.inputs.size() != block.inputs.size()) continue;
            bool same = true;
            for (size_t i = 0; i < size; ++i) {
                for (size_t j = 0; j < size; ++j) same = same && earlier.A[i][j].is_equal(block.A[i][j]);
                for (size_t k = 0; k < block.inputs.size(); ++k) same = same && earlier.B[i][k].is_equal(block.B[i][k]);
            }
            if (same) block.same_as = static_cast<int>(e);
        }
    }
    // One Ad, Bd per distinct block, numbered when there are several.
    size_t distinct = 0;
    for (const LinearBlock& block : blocks) distinct += block.same_as < 0 ? 1 : 0;
    size_t number = 0;
    for (LinearBlock& block : blocks) {
        if (block.same_as >= 0) {
            block.Ad = blocks[static_cast<size_t>(block.same_as)].Ad;
            block.Bd = blocks[static_cast<size_t>(block.same_as)].Bd;
            continue;
        }
        const std::string suffix = distinct > 1 ? std::to_string(number++) : "";
        block.Ad = "hold_Ad" + suffix;
        block.Bd = block.inputs.empty() ? "" : "hold_Bd" + suffix;
    }
    return blocks;
}

std::optional<LinearStates> linear_states(const Law& law, const lst& signals, const std::string& measured) {
    std::map<std::string, std::string> input_text;  // name -> C++ text, for measurements and outputs
    std::vector<std::string> order;
    for (size_t i = 0; i < law.measurements.size(); ++i) {
        input_text[law.measurements[i].name] = fmt::format("{}[{}]", measured, i);
        order.push_back(law.measurements[i].name);
    }
    for (size_t j = 0; j < law.plant_input_symbols.size(); ++j) {
        input_text[law.plant_input_symbols[j].get_name()] = fmt::format("out.u[{}]", j);
        order.push_back(law.plant_input_symbols[j].get_name());
    }
    // A tracking law's reference is held over the step as its measurements are (the caller passes
    // both at the start of the period): an input w like them.
    for (const Reference& ref : law.references)
        for (size_t k = 0; k < ref.derivatives.size(); ++k) {
            input_text[ref.derivatives[k].get_name()] = fmt::format("r.{}[{}]", ref.output, k);
            order.push_back(ref.derivatives[k].get_name());
        }
    // A held signal (an extension's input w) is an input of the step too.
    for (const Signal& sig : law.signals)
        if (sig.held) {
            input_text[sig.name] = "out." + sig.name;
            order.push_back(sig.name);
        }
    std::map<std::string, size_t> state_index;
    for (size_t i = 0; i < law.states.size(); ++i) state_index[law.states[i].name] = i;
    const size_t n = law.states.size();
    LinearStates linear;
    linear.A.assign(n, std::vector<numeric>(n, 0));
    std::map<std::string, std::vector<numeric>> columns;  // by input name
    for (size_t i = 0; i < n; ++i) {
        const ex rate = law.states[i].derivative.subs(signals);
        lst zero;
        for (const ex& x : symbols_of(rate)) {
            const std::string name = ex_to<symbol>(x).get_name();
            const bool state = state_index.count(name) > 0;
            if (!state && !input_text.count(name)) return std::nullopt;  // a parameter or gain: not a number
            const ex coefficient = derivative(rate, ex_to<symbol>(x)).evalf();
            if (!is_a<numeric>(coefficient) || !ex_to<numeric>(coefficient).is_real()) return std::nullopt;
            if (state) linear.A[i][state_index[name]] = ex_to<numeric>(coefficient);
            else columns.try_emplace(name, std::vector<numeric>(n, 0)).first->second[i] = ex_to<numeric>(coefficient);
            zero.append(x == 0);
        }
        const ex offset = rate.subs(zero).evalf();
        if (!is_a<numeric>(offset) || !ex_to<numeric>(offset).is_zero()) return std::nullopt;
    }
    linear.B.assign(n, {});
    for (const std::string& name : order) {
        const auto it = columns.find(name);
        if (it == columns.end()) continue;
        linear.inputs.push_back(input_text[name]);
        for (size_t i = 0; i < n; ++i) linear.B[i].push_back(it->second[i]);
    }
    if (linear.inputs.empty()) return std::nullopt;
    linear.blocks = linear_blocks(linear);
    return linear;
}

// How step() advances a law's nonlinear states with y and u held over the
// step h, in one straight line of arithmetic (no rate function called twice,
// no vectors copied):
//  - a state whose rate is -a z + r, with a of the parameters only and r free
//    of the controller's states (a filter of the held inputs; an integrator
//    for a = 0), by Heun's method in closed form: for such a rate the two
//    stages give z+ = z + h (1 - a h / 2) z', the same numbers for one
//    evaluation of z';
//  - the others, in the law's order, by the midpoint rule: z+ = z + h f(mid),
//    the linear states at the mean of their ends, the states before at the
//    mean of theirs, the state itself and those after at the start. That is
//    second order when no rate depends (almost everywhere) on its own state
//    or on a later one: the adaptive estimates, whose own value enters only
//    their projection's side(). Where that fails, none of this applies
//    (std::nullopt) and step() takes a step of Heun's method.
struct StepPlan {
    std::vector<bool> linear;  // per state: linear in itself, as above
    std::vector<ex> rate_of;  // per linear state: a (0 for an integrator)
};

std::optional<StepPlan> step_plan(const Law& law, const lst& signals) {
    const size_t n = law.states.size();
    // What varies from call to call or within a step: the states, the measurements, the inputs, the references.
    std::set<std::string> varying;
    for (const ControllerState& z : law.states) varying.insert(z.name);
    for (const Variable& v : law.measurements) varying.insert(v.name);
    for (const realsymbol& u : law.plant_input_symbols) varying.insert(u.get_name());
    for (const Signal& sig : law.signals)
        if (sig.held) varying.insert(sig.name);
    for (const Reference& r : law.references)
        for (const realsymbol& d : r.derivatives) varying.insert(d.get_name());
    auto parameters_only = [&](const ex& e) {
        for (const ex& x : symbols_of(e))
            if (varying.count(ex_to<symbol>(x).get_name())) return false;
        return true;
    };
    StepPlan plan;
    plan.linear.assign(n, false);
    plan.rate_of.assign(n, ex(0));
    std::vector<ex> f;
    for (const ControllerState& z : law.states) f.push_back(z.derivative.subs(signals));
    std::vector<size_t> rest;
    for (size_t i = 0; i < n; ++i) {
        bool linear = true;
        for (size_t l = 0; l < n && linear; ++l)
            if (l != i) linear = vanishes(derivative(f[i], ex_to<symbol>(law.states[l].symbol)));
        const ex a = -derivative(f[i], ex_to<symbol>(law.states[i].symbol));
        linear = linear && parameters_only(a);
        if (!linear) {
            rest.push_back(i);
            continue;
        }
        plan.linear[i] = true;
        plan.rate_of[i] = vanishes(a) ? ex(0) : a;
    }
    // The midpoint rule's condition: no rate of the rest depends on its own state or a later one.
    for (size_t j = 0; j < rest.size(); ++j)
        for (size_t l = j; l < rest.size(); ++l)
            if (!vanishes(derivative(f[rest[j]], ex_to<symbol>(law.states[rest[l]].symbol)))) return std::nullopt;
    return plan;
}

std::string matrix_literal(const std::vector<std::vector<numeric>>& rows) {
    std::string s;
    for (const auto& row : rows)
        for (const numeric& v : row) s += (s.empty() ? "" : ", ") + scalar_literal(v);
    return "{{" + s + "}}";
}

// The names of a block's states, and of its inputs: "a, b" and "y[0], y[1]".
std::string block_states(const Law& law, const LinearBlock& block) {
    std::string s;
    for (size_t i : block.states) s += (s.empty() ? "" : ", ") + law.states[i].name;
    return s;
}

std::string block_inputs(const LinearStates& linear, const LinearBlock& block) {
    std::string s;
    for (size_t k : block.inputs) s += (s.empty() ? "" : ", ") + linear.inputs[k];
    return s;
}

// The Memory fields of the discretisation: hold_step, and Ad, Bd per distinct block.
std::string linear_memory(const Law& law, const LinearStates& linear) {
    std::string s = "    // The exact discretisation step() advances the states with, for the step hold_step\n"
                    "    // (0: not yet computed; step() computes it when dt differs)";
    s += linear.blocks.size() > 1 ? ": Ad and Bd of the blocks of states\n"
                                    "    // that advance independently, one pair for the blocks with the same A and B.\n"
                                  : ".\n";
    s += "    Scalar hold_step = Scalar(0);\n";
    const bool several = linear.blocks.size() > 1;
    for (size_t b = 0; b < linear.blocks.size(); ++b) {
        const LinearBlock& block = linear.blocks[b];
        if (block.same_as >= 0) continue;
        std::string states, inputs;
        for (const LinearBlock& user : linear.blocks)
            if (user.Ad == block.Ad) {
                states += (states.empty() ? "z = (" : ", (") + block_states(law, user) + ")";
                inputs += (inputs.empty() ? "w = (" : ", (") + block_inputs(linear, user) + ")";
            }
        const size_t size = block.states.size();
        s += field("    ", fmt::format("ctrlgen::Matrix<Scalar, {0}, {0}> {1}{{}};", size, block.Ad),
                   several ? doc_comment("", states) : "");
        if (!block.Bd.empty())
            s += field("    ", fmt::format("ctrlgen::Matrix<Scalar, {}, {}> {}{{}};", size, block.inputs.size(), block.Bd),
                       several ? doc_comment("", inputs) : "");
    }
    return s;
}

// prepare(memory, dt) of linear states: each distinct block's Ad, Bd by
// ctrlgen::zero_order_hold of its own A and B.
std::string linear_prepare(const Law& law, const LinearStates& linear) {
    std::string s = "// The discretisation for the step dt, into memory: what step() computes when dt differs from\n"
                    "// the last call's. Call it before the control loop starts, so that the first period costs\n"
                    "// what the others do.\ntemplate <typename Scalar>\n"
                    "inline void prepare(Memory<Scalar>& memory, Scalar dt) noexcept {\n";
    const bool several = linear.blocks.size() > 1;
    for (size_t b = 0; b < linear.blocks.size(); ++b) {
        const LinearBlock& block = linear.blocks[b];
        if (block.same_as >= 0) continue;
        const size_t size = block.states.size(), m = block.inputs.size();
        const std::string number = block.Ad.substr(std::string("hold_Ad").size());
        if (several) {
            auto reads = [&](const LinearBlock& user) {
                return block_states(law, user) + (m ? " from " + block_inputs(linear, user) : ", reading no input");
            };
            std::string text = reads(block), same;
            for (const LinearBlock& user : linear.blocks)
                if (&user != &block && user.Ad == block.Ad) same += (same.empty() ? "" : "; ") + reads(user);
            if (!same.empty()) text += ", and with the same A and B: " + same;
            s += comment("    ", text + ".");
        }
        s += statement("    ", fmt::format("const ctrlgen::Matrix<Scalar, {}, {}> A{}", size, size, number),
                       matrix_literal(block.A), ";");
        if (m) {
            s += statement("    ", fmt::format("const ctrlgen::Matrix<Scalar, {}, {}> B{}", size, m, number),
                           matrix_literal(block.B), ";");
            s += fmt::format("    ctrlgen::zero_order_hold(A{0}, B{0}, dt, memory.{1}, memory.{2});\n", number, block.Ad,
                             block.Bd);
        } else {
            s += fmt::format("    const ctrlgen::Matrix<Scalar, {0}, 0> B{1}{{}};\n    ctrlgen::Matrix<Scalar, {0}, 0> Bd{1}{{}};\n",
                             size, number);
            s += fmt::format("    ctrlgen::zero_order_hold(A{0}, B{0}, dt, memory.{1}, Bd{0});\n", number, block.Ad);
        }
    }
    return s + "    memory.hold_step = dt;\n}\n\n";
}

// The states' new values z[i] in step(): z+ = Ad z + Bd w block by block,
// the structurally nonzero products only.
std::string linear_update(const Law& law, const LinearStates& linear) {
    std::string s = linear.blocks.size() > 1
        ? fmt::format("    // z+ = Ad z + Bd w in {} independent blocks, the products that are not 0 for every dt.\n",
                      linear.blocks.size())
        : "    // z+ = Ad z + Bd w, the products that are not 0 for every dt.\n";
    s += "    ControllerStateVector<Scalar> z{};\n";
    for (const LinearBlock& block : linear.blocks)
        for (size_t i = 0; i < block.states.size(); ++i) {
            std::vector<std::string> terms;
            for (size_t j = 0; j < block.states.size(); ++j)
                if (block.Ad_nonzero[i][j])
                    terms.push_back(fmt::format("memory.{}({}, {})*memory.{}", block.Ad, i, j, law.states[block.states[j]].name));
            for (size_t k = 0; k < block.inputs.size(); ++k)
                if (block.Bd_nonzero[i][k])
                    terms.push_back(fmt::format("memory.{}({}, {})*{}", block.Bd, i, k, linear.inputs[block.inputs[k]]));
            // Lines broken between the products, never inside one.
            std::string line = fmt::format("    z[{}] = {}", block.states[i], terms[0]);
            for (size_t t = 1; t < terms.size(); ++t) {
                const bool last = t + 1 == terms.size();
                if (line.size() + 3 + terms[t].size() + (last ? 1 : 2) > kLineWidth) {
                    s += line + " +\n";
                    line = "            " + terms[t];
                } else {
                    line += " + " + terms[t];
                }
            }
            s += line + ";\n";
        }
    return s;
}

// e with `values` substituted except inside side() and sign(): those stay at
// the start of the step (they switch only where their argument crosses 0,
// between one step and the next; the start's are the ones control() computed).
ex substituted_outside_sides(const ex& e, const lst& values) {
    struct Outside : map_function {
        const lst& values;
        explicit Outside(const lst& v) : values(v) {}
        ex operator()(const ex& x) override {
            if (is_ex_the_function(x, side) || is_ex_the_function(x, sign)) return x;
            if (is_a<symbol>(x)) return x.subs(values);
            return x.map(*this);
        }
    } outside(values);
    return outside(e);
}

// A rate project(r, z, low, high) of its own state z, with r free of z: step() takes the
// midpoint step of r and stops it at the bound (ctrlgen::project_step).
bool projected_rate(const ex& rate, const ex& z) {
    return is_ex_the_function(rate, project) && rate.op(1).is_equal(z) && !depends_on(rate.op(0), lst{z}) &&
           !depends_on(rate.op(2), lst{z}) && !depends_on(rate.op(3), lst{z});
}

// prepare() and step() up to the new values next_<state> (which the caller
// stores) for states advanced as `plan` says (step_plan()). `arguments`:
// control()'s, after the leading k.
std::string straight_step(const Model& model, const Law& law, std::map<std::string, std::string> access,
                       const std::string& measured, const StepPlan& plan, const lst& signals,
                       const std::string& signature, const std::string& arguments, CoefficientSet* coefficients) {
    const size_t n = law.states.size();
    std::set<std::string> parameters = model_parameters(model);
    for (const LawParameter& p : law.parameters) parameters.insert(p.name);
    std::string s;
    if (!coefficients)
        s += "// Nothing to compute ahead for a step length (every controller has prepare(memory, dt)).\n"
             "template <typename Scalar>\ninline void prepare(Memory<Scalar>&, Scalar) noexcept {}\n\n";
    std::vector<std::string> linear_names, midpoint_names, projected_names;
    for (size_t i = 0; i < n; ++i) (plan.linear[i] ? linear_names : midpoint_names).push_back(law.states[i].name);
    for (size_t i = 0; i < n; ++i)
        if (!plan.linear[i] && projected_rate(law.states[i].derivative.subs(signals), law.states[i].symbol))
            projected_names.push_back(law.states[i].name);
    auto list = [](const std::vector<std::string>& names) {
        std::string t;
        for (size_t i = 0; i < names.size(); ++i) t += (i ? (i + 1 == names.size() ? " and " : ", ") : "") + names[i];
        return t;
    };
    std::string what;
    if (!linear_names.empty())
        what = list(linear_names) + (linear_names.size() == 1 ? " is" : " are") + " linear in " +
               (linear_names.size() == 1 ? "itself" : "themselves") +
               " (z' = -a z + ...): Heun's step in closed form, z+ = z + dt (1 - a dt/2) z'";
    if (!midpoint_names.empty())
        what += (what.empty() ? "" : "; ") + list(midpoint_names) + " by the midpoint rule (second order: a rate reads the states before it at "
                "the middle of the step, itself only in side() or project()" +
                (projected_names.empty() ? std::string() : "; " + list(projected_names) + " stopped at a projection bound the step reaches") + ")";
    s += comment("", "One control period: u = control(...) at " + measured + ", applied and held for dt; the controller's "
                     "states advance by dt with " + measured + " and u held: " + what + ".");
    s += signature;
    s += "    const Control<Scalar> out = control(" + arguments + ", memory);\n";
    s += "    if (out.mode == Mode::fault) return out;  // the states stay as they were\n";
    law_access(law, access, "memory");
    reference_access(law, access);
    for (size_t j = 0; j < law.plant_input_symbols.size(); ++j) access[law.plant_input_symbols[j].get_name()] = fmt::format("out.u[{}]", j);
    for (const Signal& sig : law.signals)
        if (sig.held) access[sig.name] = "out." + sig.name;
    const realsymbol dt("dt");
    access["dt"] = "dt";
    // The new values in order, each a name the later ones read: next_<state>, and mid_<state> =
    // (start + next)/2 where a later rate reads a state at the middle of the step.
    std::vector<Assignment> targets;
    std::vector<realsymbol> next, mid;
    for (size_t i = 0; i < n; ++i) {
        next.push_back(realsymbol("next_" + law.states[i].name));
        mid.push_back(realsymbol("mid_" + law.states[i].name));
        access[next[i].get_name()] = next[i].get_name();
        access[mid[i].get_name()] = mid[i].get_name();
    }
    // The linear states' step gains dt (1 - a dt/2), one per distinct a (dt itself for a = 0).
    std::vector<std::pair<std::string, realsymbol>> gains;
    for (size_t i = 0; i < n; ++i) {
        if (!plan.linear[i]) continue;
        ex g = dt;
        if (!plan.rate_of[i].is_zero()) {
            const std::string key = to_text(plan.rate_of[i]);
            size_t q = 0;
            while (q < gains.size() && gains[q].first != key) ++q;
            if (q == gains.size()) {
                gains.push_back({key, realsymbol(fmt::format("heun_gain{}", q))});
                access[gains[q].second.get_name()] = gains[q].second.get_name();
                targets.push_back({"const Scalar " + gains[q].second.get_name(), dt * (1 - plan.rate_of[i] * dt / 2)});
            }
            g = gains[q].second;
        }
        targets.push_back({"const Scalar " + next[i].get_name(), law.states[i].symbol + g * law.states[i].derivative.subs(signals)});
    }
    std::vector<bool> has_mid(n, false);
    lst middle;
    for (size_t j = 0; j < n; ++j) {
        if (plan.linear[j]) continue;
        const ex rate = law.states[j].derivative.subs(signals);
        for (size_t l = 0; l < n; ++l) {
            const bool before = plan.linear[l] || l < j;  // the linear ones, and the midpoint ones before j
            if (!before || has_mid[l] || !depends_on(rate, lst{law.states[l].symbol})) continue;
            targets.push_back({"const Scalar " + mid[l].get_name(), (law.states[l].symbol + next[l]) / 2});
            middle.append(law.states[l].symbol == mid[l]);
            has_mid[l] = true;
        }
        // A projected rate, project(r, z, low, high) with r free of z: the midpoint step of r, stopped
        // at the bound it reaches within the step (second order, and where the exact solution stops).
        const ex& z = law.states[j].symbol;
        if (projected_rate(rate, z)) {
            targets.push_back({"const Scalar " + next[j].get_name(),
                               project_step(z, dt * rate.op(0).subs(middle), rate.op(2), rate.op(3))});
            continue;
        }
        // The state's own value, which its rate reads only in side() (where a projection stops it), by
        // Heun's method: at the start and at the end of an Euler step (a full step where both agree).
        const ex at_start = substituted_outside_sides(rate, middle);
        if (!depends_on(at_start, lst{z})) {  // the rate does not read the state itself: the midpoint step is all
            targets.push_back({"const Scalar " + next[j].get_name(), law.states[j].symbol + dt * at_start});
            continue;
        }
        const realsymbol end("euler_" + law.states[j].name);
        access[end.get_name()] = end.get_name();
        targets.push_back({"const Scalar " + end.get_name(), law.states[j].symbol + dt * at_start});
        const ex at_end = at_start.subs(law.states[j].symbol == end);
        targets.push_back({"const Scalar " + next[j].get_name(), law.states[j].symbol + dt * (at_start + at_end) / 2});
    }
    s += assignments(access, folded_constants(model), parameters, targets, "    ", {}, nullptr, nullptr, coefficients);
    return s;
}

// controller_rates() and step() of a dynamic law.
// `signals` as signal_expressions() gives them (evaluate() computes the
// signals; here they are their expressions), `linear` as linear_states().
// With `coefficients`, the overloads that take a Coefficients k (prepare() is not repeated).
std::string dynamics(const Model& model, const Law& law, std::map<std::string, std::string> access, const std::string& measured,
                     const lst& signals, const std::optional<LinearStates>& linear,
                     const std::optional<StepPlan>& plan, CoefficientSet* coefficients = nullptr) {
    const auto step_access = access;  // the law's parameters; step() adds the rest
    const std::string k = coefficients ? "k, " : "";
    // The leading parameters of a signature, and what follows them.
    const std::string lead = coefficients ? kCoefficientsLead : kParamsAndGains;
    const std::string then = coefficients ? std::string(kParamsAndGains) + ", " : "";
    law_access(law, access, "");
    reference_access(law, access);
    const bool tracks = !law.references.empty();
    const std::string r = tracks ? ", r" : "", reference_parameter = tracks ? ", const Reference<Scalar>& r" : "";
    for (size_t j = 0; j < law.plant_input_symbols.size(); ++j) access[law.plant_input_symbols[j].get_name()] = fmt::format("u[{}]", j);
    std::vector<Assignment> targets;
    for (size_t i = 0; i < law.states.size(); ++i)
        targets.push_back({fmt::format("out[{}]", i), law.states[i].derivative.subs(signals)});
    std::set<std::string> parameters = model_parameters(model);
    for (const LawParameter& p : law.parameters) parameters.insert(p.name);
    const std::string body =
        assignments(access, folded_constants(model), parameters, targets, "    ", {}, nullptr, nullptr, coefficients);
    const std::string measured_type = std::string(law.reads_outputs ? "MeasurementVector" : "StateVector") + "<Scalar>";
    const std::string input = fmt::format("ctrlgen::Vector<Scalar, {}>", law.plant_inputs.size());
    std::string s = "// d/dt of the controller's states z at the measurements " + measured + " with the inputs u applied.\n" +
                    signature("ControllerStateVector", "controller_rates",
                              then + "const " + measured_type + "& " + measured + reference_parameter + ", const " + input +
                                  "& u, const ControllerStateVector<Scalar>& z", lead);
    std::vector<std::pair<std::string, std::string>> arguments = {{"p", "p."}, {"c", "c."}, {measured, measured + "["}, {"u", "u["}, {"z", "z["}};
    if (coefficients) arguments.insert(arguments.begin(), {"k", "k."});
    if (tracks) arguments.push_back({"r", "r."});
    s += unused(body, arguments, "    ");
    s += "    ControllerStateVector<Scalar> out{};\n" + body + "    return out;\n}\n\n";
    const std::string signature = coefficients
        ? ctrlgen::signature("Control", "step", then + "const " + measured_type + "& " + measured + reference_parameter +
                                                    ", Memory<Scalar>& memory, Scalar dt", lead)
        : "template <typename Scalar>\n"
         "inline Control<Scalar> step(const Params<Scalar>& p, const Gains<Scalar>& c, const " + measured_type + "& " +
         measured + ",\n                           " + (tracks ? "const Reference<Scalar>& r, " : "") +
         "Memory<Scalar>& memory, Scalar dt) noexcept {\n";
    if (linear) {
        const size_t m = linear->inputs.size();
        s += "// One control period: u = control(...) at " + measured + ", applied and held for dt. The controller's\n"
             "// states are linear, z' = A z + B w with w = (";
        for (size_t j = 0; j < m; ++j) s += (j ? ", " : "") + linear->inputs[j];
        s += ") held over the\n// step, and advance by their exact discretisation z+ = Ad z + Bd w, computed when dt changes.\n";
        if (linear->blocks.size() > 1)
            s += fmt::format("// A is block diagonal: {} blocks of states that advance independently (equal ones share Ad, Bd).\n",
                             linear->blocks.size());
        s = (coefficients ? "" : linear_prepare(law, *linear)) + s + signature;
        s += "    const Control<Scalar> out = control(" + k + "p, c, " + measured + r + ", memory);\n";
        s += "    if (out.mode == Mode::fault) return out;  // the states stay as they were\n";
        s += "    if (!(memory.hold_step == dt)) prepare(memory, dt);\n";
        s += linear_update(law, *linear);
    } else if (plan) {
        s += straight_step(model, law, step_access, measured, *plan, step_signal_expressions(law), signature, k + "p, c, " + measured + r,
                           coefficients);
    } else {
        if (!coefficients)
            s += "// Nothing to compute ahead for a step length: the states are nonlinear (step() integrates them).\n"
                 "template <typename Scalar>\ninline void prepare(Memory<Scalar>&, Scalar) noexcept {}\n\n";
        s += "// One control period: u = control(...) at " + measured +
             ", applied and held for dt; the controller's\n// states advance by dt (Heun's method, second order, " + measured +
             " and u held: they are slow\n// against a control period, and it needs half the rate evaluations of RK4).\n" + signature;
        s += "    const Control<Scalar> out = control(" + k + "p, c, " + measured + r + ", memory);\n";
        s += "    if (out.mode == Mode::fault) return out;  // the states stay as they were\n";
        s += "    ControllerStateVector<Scalar> z{};\n";
        for (size_t i = 0; i < law.states.size(); ++i) s += fmt::format("    z[{}] = memory.{};\n", i, law.states[i].name);
        s += "    const auto rates = [&](Scalar, const ControllerStateVector<Scalar>& at) noexcept {\n"
             "        return controller_rates(" + k + "p, c, " + measured + r + ", out.u, at);\n    };\n";
        s += "    z = ctrlgen::heun_step(rates, Scalar(0), z, dt);\n";
    }
    // Anti-windup by conditional integration: while an input is at its limit
    // the states with integral action keep their values.
    const std::vector<std::string> limited = limited_modes(law);
    bool holds = false;
    for (const ControllerState& z : law.states) holds = holds || z.integrates;
    if (holds && !limited.empty()) {
        std::vector<std::string> tests;
        for (const std::string& m : limited) tests.push_back("out.mode == Mode::" + m);
        s += "    // An input at its limit: the integrating states hold (anti-windup).\n";
        std::string any;
        for (const std::string& t : tests) any += (any.empty() ? "" : " || ") + t;
        s += statement("    ", "const bool limited = ", any, ";");
    }
    for (size_t i = 0; i < law.states.size(); ++i)
        s += fmt::format("    {}memory.{} = {};\n", holds && !limited.empty() && law.states[i].integrates ? "if (!limited) " : "",
                         law.states[i].name, plan ? "next_" + law.states[i].name : fmt::format("z[{}]", i));
    s += "    return out;\n}\n\n";
    return s;
}


// An overload that forwards to another (the same calls for every controller):
// `name(p, c, measured<reference><rest>) { return call; }`.
// With `coefficients`, the overload that takes a Coefficients k first.
std::string forwarding(const std::string& result, const std::string& name, const std::string& measured_type,
                       const std::string& measured, const std::string& reference, const std::string& rest,
                       const std::string& call, bool coefficients = false) {
    const std::string then = coefficients ? std::string(kParamsAndGains) + ", " : "";
    return signature(result, name, then + "const " + measured_type + "& " + measured + reference + rest,
                     coefficients ? kCoefficientsLead : kParamsAndGains) +
           "    return " + call + ";\n}\n\n";
}

}  // namespace

// The header's account of the Params fields the law does not follow: those
// it was designed with (Law::design_time) and those it neither reads nor was
// designed with. Empty when the law reads every field.
std::string parameters_comment(const Model& model, const Law& law) {
    std::string s;
    if (!law.design_time.empty())
        s += comment("", "Design-time constants: these values of Params fields were used when this law was generated, "
                         "and the law does not read the fields, so changing them at run time changes nothing in the law "
                         "(design_matches(p) is false then); regenerate to change them. " +
                             design_time_summary(law) + ".");
    std::string not_read;
    for (const std::string& name : parameters_not_read(model, law)) not_read += (not_read.empty() ? "" : ", ") + name;
    if (!not_read.empty())
        s += comment("", "Not read by this law (nor used in its design): " + not_read + ".");
    return s;
}

// kDesignTimeParameters, the generation-time values and design_matches(p):
// false when a design-time field of p differs from its value by more than
// 1e-6 of it (what float's rounding of a value read from elsewhere leaves),
// or is not a number. Constexpr and once per change of p, not per call.
std::string design_check(const Model& model, const Law& law) {
    std::vector<const DesignTimeParameter*> fields;
    for (const DesignTimeParameter& d : law.design_time)
        for (const Parameter& q : model.parameters)
            if (q.name == d.name && !q.fold) fields.push_back(&d);  // a folded one is no field
    std::string s =
        "// The Params fields this law was designed with and does not read (the comment at the top):\n"
        "// design_matches(p) is false when p holds another value of one of them (beyond 1e-6 of it).\n"
        "// Check it where the parameters are set, not per call; it is constexpr, so constant\n"
        "// parameters can be held to the design by static_assert(design_matches(p)).\n";
    s += fmt::format("constexpr int kDesignTimeParameters = {};\n", fields.size());
    if (!fields.empty()) {
        s += "namespace design_time {\n";
        for (const DesignTimeParameter* d : fields) s += "constexpr double " + d->name + " = " + shortest(d->value) + ";\n";
        s += "}  // namespace design_time\n";
    }
    s += "template <typename Scalar>\nconstexpr bool design_matches(const Params<Scalar>& p) noexcept {\n";
    if (fields.empty()) return s + "    static_cast<void>(p);\n    return true;\n}\n";
    std::vector<std::string> tests;  // one line each
    for (const DesignTimeParameter* d : fields) {
        const std::string field = "p." + d->name, value = "Scalar(design_time::" + d->name + ")";
        if (d->value == 0) {
            tests.push_back(field + " == Scalar(0)");
        } else {
            const std::string tolerance = fmt::format("Scalar({:.6g})", std::abs(d->value) * 1e-6);
            tests.push_back(field + " - " + value + " <= " + tolerance);
            tests.push_back(value + " - " + field + " <= " + tolerance);
        }
    }
    std::string body;
    for (size_t i = 0; i < tests.size(); ++i) body += (i ? " &&\n           " : "    return ") + tests[i];
    return s + body + ";\n}\n";
}

std::string controller_header(const Model& model, const Law& law) {
    auto access = model_access(model);
    for (const LawParameter& p : law.parameters) access[p.name] = "c." + p.name;
    const auto plain_access = access;
    for (const Signal& sig : law.signals)
        if (sig.in_output) access[sig.name] = sig.name;
    if (law.remembers_mode) access[law.previous_mode.get_name()] = "static_cast<Scalar>(memory.mode)";
    law_access(law, access, "memory");
    reference_access(law, access);
    const bool dynamic = !law.states.empty();
    const bool tracks = !law.references.empty();
    const std::string reference_parameter = tracks ? ", const Reference<Scalar>& r" : "";
    const std::string measured = law.reads_outputs ? "y" : "x";
    const lst signals = signal_expressions(law), step_signals = step_signal_expressions(law);
    const std::optional<LinearStates> linear = dynamic ? linear_states(law, step_signals, measured) : std::nullopt;
    const std::optional<StepPlan> plan = dynamic && !linear ? step_plan(law, step_signals) : std::nullopt;
    const std::string measured_type = std::string(law.reads_outputs ? "MeasurementVector" : "StateVector") + "<Scalar>";

    std::string s = generated_banner(model);
    s += comment("", "Controller `" + law.name + "` (method " + law.method + "): " + law.doc + ".");
    for (const std::string& warning : law.warnings) s += comment("", "WARNING: " + warning + ".");
    s += parameters_comment(model, law);
    s += "#pragma once\n\n#include <cmath>\n#include <cstdint>\n\n#include \"ctrlgen/runtime.hpp\"\n#include \"model.hpp\"\n\n";
    s += "namespace " + model.name + " {\nnamespace " + law.name + " {\n\n";
    s += "// Gains and design constants; the defaults are the spec's values.\ntemplate <typename Scalar>\nstruct Gains {\n";
    for (const LawParameter& p : law.parameters)
        s += field("    ", "Scalar " + p.name + " = Scalar(" + shortest(p.value) + ");", doc_comment("", p.doc));
    s += "};\n\n";
    if (!law.references.empty()) {
        s += "// The trajectory the law tracks, per output its desired value and derivatives: entry k is\n"
             "// d^k y_d/dt^k, up to the output's relative degree. All zero: regulation to y = 0.\n"
             "template <typename Scalar>\nstruct Reference {\n";
        for (const Reference& ref : law.references) {
            const size_t order = ref.derivatives.size() - 1;
            // A reference of order 0 (a PID's set point, a linear design's tracking) is y_d alone.
            std::string entries = order == 0 ? ref.output + "_d" : fmt::format("{0}_d, d{0}_d/dt", ref.output);
            if (order >= 2) entries += fmt::format("{}d^{} {}_d/dt^{}", order > 2 ? ", ..., " : ", ", order, ref.output, order);
            s += field("    ", fmt::format("ctrlgen::Vector<Scalar, {}> {}{{}};", ref.derivatives.size(), ref.output),
                       doc_comment(ref.unit, entries));
        }
        s += "};\n\n";
    }
    if (law.reads_outputs) {
        // The outputs the law reads, in its own order: a vector of its own, so
        // that passing the model's whole output vector does not compile.
        s += "// What the law measures: these of the model's outputs, in this order.\n";
        s += fmt::format("constexpr int kMeasurements = {};\nnamespace measurement {{\n", law.measurements.size());
        std::vector<std::string> measured_names;
        for (const Variable& v : law.measurements) measured_names.push_back(v.name);
        s += enumeration("enum : int { ", measured_names, " };") + "}  // namespace measurement\n";
        s += "template <typename Scalar>\nusing MeasurementVector = ctrlgen::Vector<Scalar, kMeasurements>;\n\n";
    }
    s += "// `fault`: a measurement or an input was not finite; u is zero and the memory as it was.\n";
    const std::vector<std::string> modes = mode_names(law);
    if (saturates(law))
        s += "// `<mode>_saturated`: that mode's law with an input clamped to its range (Gains <input>_low,\n"
             "// <input>_high).\n";
    std::vector<std::string> with_fault = modes;
    with_fault.push_back("fault");
    s += enumeration("enum class Mode : std::uint8_t { ", with_fault, " };") + "\n";
    s += "template <typename Scalar>\nstruct Output {\n";
    s += fmt::format("    ctrlgen::Vector<Scalar, {}> u;  // ", law.plant_inputs.size());
    for (size_t i = 0; i < law.plant_inputs.size(); ++i) s += (i ? ", " : "") + law.plant_inputs[i];
    s += "\n    Mode mode;\n";
    for (const Signal& sig : law.signals)
        if (sig.in_output) s += field("    ", "Scalar " + sig.name + ";", doc_comment("", sig.doc));
    s += "};\n\n";
    s += "// What a control period needs of the law: the inputs and the mode (control() and step()\n"
         "// return it; evaluate() returns the Output, with the signals, for diagnostics).\n";
    s += "template <typename Scalar>\nstruct Control {\n";
    s += fmt::format("    ctrlgen::Vector<Scalar, {}> u;\n    Mode mode;\n", law.plant_inputs.size());
    for (const Signal& sig : law.signals)
        if (sig.held) s += field("    ", "Scalar " + sig.name + ";", doc_comment("", sig.doc + " (held over the control period)"));
    s += "};\n\n";
    // In place, so that every return of evaluate() and control() returns
    // the one named result (a copy per return costs more than the law on the target).
    s += "// What evaluate() and control() return on a fault: u zero, the mode `fault` (the signals\n"
         "// of an Output are kept, for the diagnosis).\n"
         "template <typename Result>\nconstexpr void fault(Result& out) noexcept {\n"
         "    out.u = {};\n    out.mode = Mode::fault;\n}\n\n";

    ControllerBody statements(model, law, access);
    const std::string body = statements.statements(true);
    const int operations = statements.operations();
    const std::string lean_body = statements.statements(false);
    const int lean_operations = statements.operations();
    std::string memory_parameter;
    if (dynamic) memory_parameter = std::string(", ") + (law.remembers_mode ? "" : "const ") + "Memory<Scalar>& memory";
    else if (law.remembers_mode) memory_parameter = ", Memory& memory";
    const std::string indent = "    ";
    if (dynamic) {
        s += fmt::format("constexpr int kControllerStates = {};\n", law.states.size());
        std::vector<std::string> state_names;
        for (const ControllerState& z : law.states) state_names.push_back(z.name);
        s += "namespace controller_state {\n" + enumeration("enum : int { ", state_names, " };") + "}  // namespace controller_state\n";
        s += "template <typename Scalar>\nusing ControllerStateVector = ctrlgen::Vector<Scalar, kControllerStates>;\n\n";
        s += "// The controller's own states";
        s += law.remembers_mode ? " and the mode it switched to last" : "";
        s += "; the caller owns it, one per controller instance.\n";
        s += "template <typename Scalar>\nstruct Memory {\n";
        for (const ControllerState& z : law.states)
            s += field("    ", "Scalar " + z.name + " = Scalar(" + shortest(z.initial) + ");", doc_comment("", z.doc));
        if (law.remembers_mode) s += "    Mode mode = Mode::" + law.modes[law.initial_mode].name + ";\n";
        if (linear) s += linear_memory(law, *linear);
        s += "};\n\n";
        s += "// The control law at the measurements " + measured + " and the controller's states in memory";
        s += law.remembers_mode ? " (updates the mode).\n" : " (does not change them: step() does).\n";
    } else if (law.remembers_mode) {
        s += "// What the law remembers between calls (it switches with hysteresis); the caller owns it.\n";
        s += "struct Memory {\n    Mode mode = Mode::" + law.modes[law.initial_mode].name + ";\n};\n\n";
        s += "// The control law at the measured state x; reads and updates memory.\n";
    } else {
        s += "// The control law at the measured state x.\n";
    }
    std::vector<std::pair<std::string, std::string>> args = {{"p", "p."}, {"c", "c."}, {measured, measured + "["}};
    if (tracks) args.push_back({"r", "r."});
    if (dynamic) args.push_back({"memory", "memory."});
    const std::string guard =
        float_guard(statements.outside_float_range(spec_values(model, &law)), model.name + "::" + law.name);
    // The law's functions: once with the parameters and gains (`coefficients`
    // null, the calls every controller has), once more with the
    // parameter-only coefficients read from a Coefficients k.
    auto functions = [&](CoefficientSet* coefficients) {
        const bool with_k = coefficients != nullptr;
        const std::string k = with_k ? "k, " : "";
        const std::string then = with_k ? std::string(kParamsAndGains) + ", " : "";
        const std::string lead = with_k ? kCoefficientsLead : kParamsAndGains;
        auto header = [&](const std::string& result, const std::string& name) {
            return signature(result, name, then + "const " + measured_type + "& " + measured + reference_parameter + memory_parameter,
                             lead);
        };
        auto forward = [&](const std::string& result, const std::string& name, const std::string& reference,
                           const std::string& rest, const std::string& call) {
            return forwarding(result, name, measured_type, measured, reference, rest, call, with_k);
        };
        auto arguments = args;
        if (with_k) arguments.insert(arguments.begin(), {"k", "k."});
        std::string f;
        const std::string full = with_k ? statements.statements(true, coefficients) : body;
        const int full_operations = with_k ? statements.operations() : operations;
        const std::string lean = with_k ? statements.statements(false, coefficients) : lean_body;
        const int lean_count = with_k ? statements.operations() : lean_operations;
        if (with_k) statements.finish(*coefficients);
        f += fmt::format("// {} operations (arithmetic and calls, every mode's branch counted).\n", full_operations);
        f += header("Output", "evaluate");
        f += guard + unused(full, arguments, indent);
        f += indent + "Output<Scalar> out{};\n" + full + "}\n\n";
        f += fmt::format("// The same law, u and the mode only: no diagnostic signal is stored. {} operations.\n", lean_count);
        f += header("Control", "control");
        f += guard + unused(lean, arguments, indent);
        f += indent + "Control<Scalar> out{};\n" + lean + "}\n\n";
        if (dynamic) {
            f += dynamics(model, law, plain_access, measured, signals, linear, plan, coefficients);
        } else if (!law.remembers_mode) {
            // Every controller can be called as evaluate(p, c, x, memory), so
            // code that drives any generated law needs one calling convention.
            if (!with_k)
                f += "// This law remembers nothing; Memory and the overload below give every controller\n"
                     "// the same evaluate(p, c, x, memory).\nstruct Memory {};\n\n";
            f += forward("Output", "evaluate", reference_parameter, ", Memory&",
                         "evaluate(" + k + "p, c, " + measured + (tracks ? ", r" : "") + ")");
            f += forward("Control", "control", reference_parameter, ", Memory&",
                         "control(" + k + "p, c, " + measured + (tracks ? ", r" : "") + ")");
        }
        if (!dynamic) {
            if (!with_k)
                f += "// Nothing to compute ahead for a step length (every controller has prepare(memory, dt)).\n"
                     "template <typename Scalar>\ninline void prepare(Memory&, Scalar) noexcept {}\n\n";
            f += "// One control period; this law has no states to advance: control(" + k + "p, c, " + measured +
                 (tracks ? ", r" : "") + ", memory).\n";
            f += forward("Control", "step", reference_parameter, ", Memory& memory, Scalar",
                         "control(" + k + "p, c, " + measured + (tracks ? ", r" : "") + ", memory)");
        }
        if (tracks) {
            // Without a reference the law regulates to y = 0: the same calls as
            // every other controller, for code that drives any of them.
            const std::string zero = "Reference<Scalar>{}";
            f += "// Regulation to y = 0: the calls above with the reference zero.\n";
            if (!law.remembers_mode && !dynamic) {
                f += forward("Output", "evaluate", "", "", "evaluate(" + k + "p, c, " + measured + ", " + zero + ")");
                f += forward("Control", "control", "", "", "control(" + k + "p, c, " + measured + ", " + zero + ")");
            }
            const std::string memory = dynamic ? std::string(law.remembers_mode ? "" : "const ") + "Memory<Scalar>& memory"
                                               : "Memory& memory";
            f += forward("Output", "evaluate", "", ", " + memory,
                         "evaluate(" + k + "p, c, " + measured + ", " + zero + ", memory)");
            f += forward("Control", "control", "", ", " + memory,
                         "control(" + k + "p, c, " + measured + ", " + zero + ", memory)");
            if (dynamic)
                f += forward("ControllerStateVector", "controller_rates", "",
                             fmt::format(", const ctrlgen::Vector<Scalar, {}>& u, const ControllerStateVector<Scalar>& z",
                                         law.plant_inputs.size()),
                             "controller_rates(" + k + "p, c, " + measured + ", " + zero + ", u, z)");
            f += forward("Control", "step", "", dynamic ? ", Memory<Scalar>& memory, Scalar dt" : ", Memory& memory, Scalar dt",
                         "step(" + k + "p, c, " + measured + ", " + zero + ", memory, dt)");
        }
        return f;
    };
    s += functions(nullptr);
    // Runtime parameters: the same calls with the parameter-only coefficients
    // computed ahead, when the parameters change, instead of every period.
    CoefficientSet coefficients;
    const std::string with_coefficients = functions(&coefficients);
    s += "// Runtime parameters: the law's parameter-only coefficients (its products, quotients and sums\n"
         "// of parameters and gains), which the calls above compute on every call. coefficients(p, c)\n"
         "// computes them, once and again whenever a parameter or gain changes; the calls below take\n"
         "// them as k, and read k.kN instead of computing it: with p and c in RAM, as firmware that\n"
         "// tunes them has them, a call costs about what it does with the parameters folded as numbers.\n";
    s += "template <typename Scalar>\nstruct Coefficients {\n";
    for (size_t i = 0; i < coefficients.size(); ++i) s += fmt::format("    Scalar k{}{{}};\n", i);
    s += "};\n\n";
    s += fmt::format("// The {} parameter-only coefficients at p and c.\n", coefficients.size());
    s += "template <typename Scalar>\n"
         "inline Coefficients<Scalar> coefficients(const Params<Scalar>& p, const Gains<Scalar>& c) noexcept {\n";
    const std::string coefficient_statements = cpp_statements(coefficients.pool(), coefficients.statements(), indent);
    s += guard + unused(coefficient_statements, {{"p", "p."}, {"c", "c."}}, indent);
    s += indent + "Coefficients<Scalar> k{};\n" + coefficient_statements + indent + "return k;\n}\n\n";
    s += with_coefficients;
    // The same spelling for every controller, for code that drives any of them.
    s += "// What evaluate() measures and what it keeps, spelled the same for every controller.\n";
    s += "template <typename Scalar>\nusing Measurements = " + measured_type + ";\n";
    s += "// What evaluate() reads of the plant in state x.\ntemplate <typename Scalar>\n"
         "inline Measurements<Scalar> measure(const Params<Scalar>& p, const StateVector<Scalar>& x) noexcept {\n";
    if (law.reads_outputs) {
        std::string list;
        for (size_t i = 0; i < law.measurements.size(); ++i) list += (i ? ", " : "") + std::string("y[output::") + law.measurements[i].name + "]";
        s += "    const OutputVector<Scalar> y = outputs(p, x);\n" + statement("    ", "return {{", list, "}};") + "}\n";
    } else {
        s += "    static_cast<void>(p);\n    return x;\n}\n";
    }
    s += "template <typename Scalar>\nusing ControllerMemory = " + std::string(dynamic ? "Memory<Scalar>" : "Memory") + ";\n";
    s += std::string("constexpr bool kTracks = ") + (tracks ? "true;  // evaluate(p, c, " + measured + ", r, ...) follows a Reference" : std::string("false;")) + "\n";
    s += std::string("constexpr bool kHasStates = ") +
         (dynamic ? "true;  // step(p, c, " + measured + ", memory, dt) advances them" : "false;  // step() is control()") +
         "\n";
    s += design_check(model, law) + "\n";
    s += "}  // namespace " + law.name + "\n}  // namespace " + model.name + "\n";
    return s;
}

}  // namespace ctrlgen
