#include "emit/report.hpp"

#include "emit/cpp_emitter.hpp"
#include "emit/latex.hpp"
#include "symbolic/calculus.hpp"

#include <fmt/format.h>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Prose of a method or spec (law docs, mode docs, report paragraphs) as
// Markdown text: a `*` in a plain-text formula (M*v + n) would open italics,
// and in a table cell a `|` (|x3| <= epsilon) would end the cell. Inline
// math ($...$) and code (`...`) are left as they are.
std::string markdown_text(const std::string& text, bool in_table = false) {
    std::string out;
    bool math = false, code = false;
    for (char c : text) {
        if (c == '$' && !code) math = !math;
        else if (c == '`' && !math) code = !code;
        else if (!math && !code && (c == '*' || (in_table && c == '|'))) out += '\\';
        out += c;
    }
    return out;
}


std::string display(const std::string& lhs, const ex& rhs) { return "$$" + lhs + " = " + latex(rhs) + "$$\n\n"; }

// A method's paragraphs: text, then its equations.
std::string report_items(const std::vector<ReportItem>& items) {
    std::string s;
    for (const ReportItem& item : items) {
        s += markdown_text(item.text) + "\n\n";
        for (const auto& [lhs, rhs] : item.equations) s += display(lhs, rhs);
    }
    return s;
}

std::string bmatrix(const matrix& M) {
    std::string s = "\\begin{bmatrix}";
    for (unsigned i = 0; i < M.rows(); ++i) {
        for (unsigned j = 0; j < M.cols(); ++j) s += (j ? " & " : "") + latex(M(i, j));
        s += i + 1 < M.rows() ? " \\\\ " : "";
    }
    return s + "\\end{bmatrix}";
}

std::string lie_name(int k, const std::string& h) {
    if (k == 0) return h;
    if (k == 1) return "L_f " + h;
    return fmt::format("L_f^{{{}}} {}", k, h);
}

// Section 5: the sequence H_k, the chains and the flat outputs.
std::string flatness_section(const Model& model, const FlatnessAnalysis& fa) {
    std::string s;
    s += "The codistributions $\\mathcal{H}_1 = \\operatorname{span}\\{dx\\}$, $\\mathcal{H}_{k+1} = \\{\\omega \\in \\mathcal{H}_k : \\dot\\omega \\in \\mathcal{H}_k\\}$:\n\n";
    const lst x = model.state_symbols();
    auto form = [&](const OneForm& w) {
        std::string t;
        for (size_t i = 0; i < w.coefficients.size(); ++i) {
            if (w.coefficients[i].is_zero()) continue;
            const std::string c = latex(w.coefficients[i]);
            const std::string dx = "d" + latex_symbol(ex_to<symbol>(x.op(i)).get_name());
            const std::string term = w.coefficients[i].is_equal(1) ? dx : "\\left(" + c + "\\right) " + dx;
            t += (t.empty() ? "" : " + ") + term;
        }
        return t.empty() ? std::string("0") : t;
    };
    for (size_t k = 0; k < fa.H.size(); ++k) {
        std::string basis;
        for (const OneForm& w : fa.H[k].basis) basis += (basis.empty() ? "" : ", ") + form(w);
        if (!fa.H[k].basis_computed)
            s += fmt::format("$\\mathcal{{H}}_{{{}}}$: dimension {}{}, basis not computed.\n\n", k + 1, fa.dimensions[k],
                             fa.H[k].integrable ? "" : ", not integrable");
        else
            s += fmt::format("$$\\mathcal{{H}}_{{{}}} = \\operatorname{{span}}\\{{{}\\}} \\quad (\\dim {})$$\n\n", k + 1, basis, fa.dimensions[k]);
    }
    if (!fa.static_feedback_linearizable) {
        s += fa.diagnostic + ".\n\n";
    } else {
        for (const Chain& ch : fa.chains) s += fmt::format("- Brunovsky chain of length {} starting with ${}$\n", ch.length, form(ch.start));
        s += "\nFlat outputs:\n\n";
        for (const FlatOutputCandidate& c : fa.candidates) {
            std::string ys, rs, set;
            for (const ex& y : c.outputs) ys += (ys.empty() ? "" : ", ") + latex(y);
            for (int r : c.relative_degrees) rs += (rs.empty() ? "" : ", ") + std::to_string(r);
            for (const SingularFactor& f : c.singular_set) set += (set.empty() ? "" : " or ") + f.description;
            std::string factors;
            bool any_factor = false;
            for (const ex& mu : c.integrating_factors) {
                factors += (factors.empty() ? "" : ", ") + latex(mu);
                any_factor = any_factor || !mu.is_equal(1);
            }
            s += "- $(" + ys + ")$: relative degrees (" + rs + ")" +
                 (c.valid ? (set.empty() ? ", non-singular everywhere" : ", singular where " + set) : ", not valid: " + c.diagnostic) +
                 (any_factor ? "; integrating factors $(" + factors + ")$ (the differential of each output is its factor times its chain's start)" : "") + "\n";
        }
        s += "\n";
    }
    return s;
}

// Section 1: the definitions, the mass-matrix blocks with their solutions, the
// rates, the outputs, f and g.
std::string model_section(const Model& model) {
    std::string s;
    if (!model.definitions.empty()) {
        s += "Definitions (every expression below is written with them):\n\n";
        for (const Definition& def : model.definitions) s += display(latex_symbol(def.name), definition_expression(def));
    }
    for (const MassMatrixBlock& block : model.mass_matrix_blocks) {
        std::string states;
        for (size_t i : block.states) states += (states.empty() ? "" : ", ") + latex_symbol(model.states[i].name);
        s += "Mass-matrix block $M(x) \\frac{d}{dt}(" + states + ") = F$ with $M = " + bmatrix(block.M) + "$, $F = " +
             bmatrix(block.forces) + "$, solved with $M = L D L^T$ (no inverse of $M$); the factors and solutions:\n\n";
        for (const Definition& def : model.intermediates)
            if (def.where.line == block.where.line) s += display(latex_symbol(def.name), definition_expression(def));
    }
    for (const State& x : model.states) s += display("\\dot{" + latex_symbol(x.name) + "}", x.rate);
    for (const Output& o : model.outputs) s += display(latex_symbol(o.name), o.expr);
    s += "$$f(x) = " + bmatrix(model.f) + ", \\quad g(x) = " + bmatrix(model.g) + "$$\n\n";
    return s;
}

// Section 2: per output its Lie derivatives, the relative degree and the one
// at the origin.
std::string lie_derivatives_section(const Derivation& d) {
    std::string s;
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        const OutputDegree& o = d.outputs[i];
        const std::string h = latex_symbol(d.output_names[i]);
        s += "### Output $" + h + "$\n\n";
        for (size_t k = 0; k < o.lie_f.size(); ++k) s += display(lie_name(static_cast<int>(k), "h"), o.lie_f[k]);
        if (o.relative_degree) {
            const int r = *o.relative_degree;
            for (size_t j = 0; j < o.lg_lf.size(); ++j)
                s += display("L_{g_{" + std::to_string(j + 1) + "}} " + lie_name(r - 1, "h"), o.lg_lf[j]);
            s += fmt::format("Relative degree $r = {}$ (the lowest derivative of ${}$ the input reaches).\n\n", r, h);
            const PointDegree& origin = d.at_origin[i];
            if (origin.relative_degree) s += fmt::format("At the origin $x = 0$ it is {} too.\n\n", *origin.relative_degree);
            else s += "At the origin $x = 0$ the relative degree is " + origin.diagnostic + ".\n\n";
        } else {
            s += "No relative degree: " + o.diagnostic + ".\n\n";
        }
    }
    return s;
}

// Section 3: A(x), b(x), det A, the singular set and the factors left out of it.
std::string decoupling_section(const Derivation& d) {
    std::string s;
    if (d.decoupling.defined) {
        s += "$$A(x) = " + bmatrix(d.decoupling.A) + ", \\quad b(x) = " + bmatrix(d.decoupling.b) + "$$\n\n";
        if (d.decoupling.A.rows() == d.decoupling.A.cols()) s += display("\\det A", d.decoupling.determinant);
        if (!d.decoupling.diagnostic.empty()) s += d.decoupling.diagnostic + ".\n\n";
        if (!d.decoupling.singular_set.empty()) {
            s += "Singular set (A singular or undefined):\n\n";
            for (const SingularFactor& f : d.decoupling.singular_set) s += "- $" + latex(f.factor) + " = 0$ (" + f.description + ")\n";
            s += "\n";
        } else if (!d.decoupling.singular_everywhere && d.decoupling.A.rows() == d.decoupling.A.cols()) {
            s += "The decoupling matrix is non-singular everywhere.\n\n";
        }
        if (!d.decoupling.dropped.empty()) {
            s += "Factors of det A that are not part of the singular set:\n\n";
            for (const DroppedFactor& f : d.decoupling.dropped) s += "- $" + latex(f.factor) + "$: " + f.reason + "\n";
            s += "\n";
        }
    } else {
        s += d.decoupling.diagnostic + ".\n\n";
    }
    return s;
}

// Section 4: the normal-form coordinates, their inverse, the internal and the
// zero dynamics, and the verdict on them.
std::string normal_form_section(const Model& model, const Derivation& d) {
    std::string s;
    const NormalForm& nf = d.normal_form;
    if (!nf.available) {
        s += nf.diagnostic + ".\n\n";
    } else if (nf.linear_part == model.states.size()) {
        s += "The relative degrees sum to n = " + std::to_string(model.states.size()) +
             ": there are no internal dynamics (the i/o linearization linearises the whole state).\n\n";
    } else {
        s += fmt::format("The relative degrees sum to {} < n = {}: coordinates\n\n", nf.linear_part, model.states.size());
        for (size_t i = 0; i < nf.coordinates.size(); ++i) s += display(latex(nf.z.op(i)), nf.coordinates[i]);
        s += "Inverse:\n\n";
        for (const ex& eq : nf.inverse) s += display(latex(eq.op(0)), eq.op(1));
        s += "Internal dynamics under the linearizing law ($\\dot z_i = v_i$ for the linear part):\n\n";
        for (size_t j = 0; j < nf.internal.size(); ++j)
            s += display("\\dot{" + latex(nf.z.op(nf.linear_part + j)) + "}", nf.internal[j]);
        s += "Zero dynamics (outputs held at zero, $v = 0$):\n\n";
        for (size_t j = 0; j < nf.zero_dynamics.size(); ++j)
            s += display("\\dot{" + latex(nf.z.op(nf.linear_part + j)) + "}", nf.zero_dynamics[j]);
    }
    s += "**" + markdown_text(d.zero_dynamics.verdict) + ".**\n\n";
    return s;
}

// A controller's section (after its title): its doc, warnings, parameters,
// design-time constants, signals, decisions, modes and report.
std::string controller_section(const Model& model, const Law& law) {
    std::string s;
    s += markdown_text(law.doc) + ".\n\n";
    for (const std::string& warning : law.warnings) s += "**Warning:** " + markdown_text(warning) + ".\n\n";
    if (!law.parameters.empty()) {
        s += "| parameter | value | meaning |\n|---|---|---|\n";
        for (const LawParameter& p : law.parameters)
            s += "| $" + latex_symbol(p.name) + "$ | " + fmt::format("{}", p.value) + " | " + markdown_text(p.doc, true) + " |\n";
        s += "\n";
    }
    if (!law.design_time.empty())
        s += "**Design-time constants.** These values of parameters were used when the law was generated, and the law "
             "does not read them: changing them in `Params` changes nothing in it (the header's `design_matches(p)` "
             "is false then); regenerate to change them. " +
             markdown_text(design_time_summary(law)) + ".\n\n";
    std::string not_read;
    for (const std::string& name : parameters_not_read(model, law)) not_read += (not_read.empty() ? "$" : ", $") + latex_symbol(name) + "$";
    if (!not_read.empty()) s += "Not read by this law (nor used in its design): " + not_read + ".\n\n";
    for (const Signal& sig : law.signals) s += display(latex_symbol(sig.name), sig.expr);
    for (const Decision& d : law.decisions) {
        std::string any;
        for (const auto& clause : d.clauses) {
            std::string all;
            for (const ex& r : clause) all += (all.empty() ? "" : " \\wedge ") + latex(r);
            any += (any.empty() ? "" : " \\;\\vee\\; ") + (clause.size() > 1 ? "(" + all + ")" : all);
        }
        s += "Decision `" + d.name + "` (" + markdown_text(d.doc) + ") holds when $" + any + "$.\n\n";
    }
    for (size_t m = 0; m < law.modes.size(); ++m) {
        const Mode& mode = law.modes[m];
        const bool last = m + 1 == law.modes.size();
        std::string when;
        for (const ex& g : mode.guards) {
            std::string text = latex(g);
            for (const Decision& d : law.decisions)
                if (g.is_equal(is_true(d))) text = latex_symbol(d.name);
            when += (when.empty() ? "" : " \\wedge ") + text;
        }
        s += "Mode `" + mode.name + "`" + (last ? (law.modes.size() > 1 ? " (otherwise)" : "") : " when $" + when + "$") +
             (mode.doc.empty() ? "" : ": " + markdown_text(mode.doc)) + "\n\n";
        for (size_t j = 0; j < mode.outputs.size(); ++j) s += display(latex_symbol(law.plant_inputs[j]), mode.outputs[j]);
    }
    if (!law.estimator.empty())
        s += "Output feedback: the law reads the estimate of observer `" + law.estimator + "` (section Observer `" + law.estimator +
             "`); the header's loop `step()` runs both, the input acting " +
             (law.input_delay == 1 ? "from the next sample (`input_delay = 1`)" : "at once (`input_delay = 0`)") + ".\n\n";
    s += report_items(law.report);
    return s;
}

std::string observer_section(const Model& model, const Observer& o) {
    std::string measured;
    for (size_t j : o.measured) measured += (measured.empty() ? "$" : ", $") + latex_symbol(model.outputs[j].name) + "$";
    std::string s = "Method `" + o.method + "`, " + markdown_text(o.doc) + ", from the measurements " + measured +
                    " and the applied inputs.\n\n";
    if (!o.parameters.empty()) {
        s += "| gain | value | meaning |\n|---|---|---|\n";
        for (const LawParameter& p : o.parameters)
            s += "| $" + latex_symbol(p.name) + "$ | " + fmt::format("{}", p.value) + " | " + markdown_text(p.doc, true) + " |\n";
        s += "\n";
    }
    for (const std::string& w : o.warnings) s += "**Warning:** " + markdown_text(w) + "\n\n";
    return s + report_items(o.report);
}

}  // namespace

std::string derivation_report(const Model& model, const Derivation& d, const FlatnessAnalysis* flatness, const std::vector<Law>& laws,
                              const std::vector<Observer>& observers) {
    std::string s = "<!-- Generated by ctrlgen from " + spec_identity(model) + ". Do not edit: change the spec and regenerate. -->\n";
    s += "\n# " + model.name + ": derivation\n\n";
    if (!model.title.empty()) s += model.title + ".";
    if (!model.source.empty()) s += " Source: " + model.source + ".";
    s += "\n\nEverything below is derived by ctrlgen from the spec; compare it with the paper, not the other way round.\n\n";
    s += "## 1. Model\n\n" + model_section(model);
    s += "## 2. Lie derivatives and relative degrees\n\n" + lie_derivatives_section(d);
    s += "## 3. Decoupling matrix and singular set\n\n" + decoupling_section(d);
    s += "## 4. Normal form and zero dynamics\n\n" + normal_form_section(model, d);
    s += "## 5. Flatness\n\n";
    s += flatness ? flatness_section(model, *flatness)
                  : "Not run: no controller of this spec uses it (`ctrlgen analyze SPEC --flatness` runs it).\n\n";
    int section = 6;
    for (const Law& law : laws) {
        s += fmt::format("## {}. Controller `{}` ({})\n\n", section++, law.name, law.method);
        s += controller_section(model, law);
    }
    for (const Observer& o : observers) {
        s += fmt::format("## {}. Observer `{}` ({})\n\n", section++, o.name, o.method);
        s += observer_section(model, o);
    }
    return s;
}

}  // namespace ctrlgen
