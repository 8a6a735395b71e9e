// ctrlgen: generate, analyze, eval. Exit 0 on success, 1 on bad input (the
// spec), 2 on bad usage (the command line).
#include "analysis/derivation.hpp"
#include "analysis/lie.hpp"
#include "output_folder.hpp"
#include "pipeline.hpp"
#include "spec/parse.hpp"
#include "spec/spec_file.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <Eigen/Dense>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

using namespace ctrlgen;
using GiNaC::ex;
using GiNaC::lst;
using nlohmann::json;

namespace {

struct UsageError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

const char* const kUsage =
    "usage: ctrlgen generate SPEC... [-o DIR]\n"
    "       ctrlgen analyze  SPEC [--json] [--flatness]\n"
    "       ctrlgen eval     SPEC --at k=v,... [--set p=v,...] [--json] [--flatness]\n"
    "       ctrlgen VERB --help\n"
    "       ctrlgen --version\n";

const char* const kGenerateHelp =
    "usage: ctrlgen generate SPEC... [-o DIR]\n\n"
    "Emits, for every SPEC, DIR/NAME/model.hpp (the plant), DIR/NAME/CONTROLLER.hpp (one per\n"
    "[[controller]]) and DIR/NAME/derivation.md (the derivation, in LaTeX). DIR defaults to\n"
    "generated/. The same spec always gives the same bytes. All files or none: when a spec\n"
    "or a write fails, DIR stays as it was. Files an earlier run wrote in DIR/NAME/ that\n"
    "this one does not (a removed controller's header) are removed; other files stay. Two\n"
    "specs with one model name are an error. See docs/cli.md.\n";

const char* const kAnalyzeHelp =
    "usage: ctrlgen analyze SPEC [--json] [--flatness]\n\n"
    "Prints the derivation for all outputs of SPEC: the definitions (and the intermediates\n"
    "of mass-matrix blocks) every expression below is written with, f and g, Lie\n"
    "derivatives, relative\n"
    "degrees, decoupling matrix and its determinant, singular set, the i/o-linearizing\n"
    "law, the normal form and the zero dynamics with a stability verdict, and the\n"
    "flatness analysis: the sequence H_k, the Brunovsky chains, the flat outputs and\n"
    "their singular sets. The flatness analysis runs when a flat_linearization\n"
    "controller uses it or --flatness asks for it (it can cost more than the rest).\n";

const char* const kEvalHelp =
    "usage: ctrlgen eval SPEC --at k=v,... [--set p=v,...] [--json] [--flatness]\n\n"
    "Evaluates the derivation and every controller at a point. --at gives states, inputs\n"
    "and disturbances (those not given are 0); --set overrides parameters (those not\n"
    "given keep their spec values). Unknown names, a name given twice and --at or --set\n"
    "given twice are errors. With --json, prints one\n"
    "object: model, definitions (name: value), f, g, outputs (name, relative_degree or\n"
    "null with a diagnostic,\n"
    "lie_f, lg_lf), decoupling_matrix, decoupling (defined, singular_everywhere and a\n"
    "diagnostic when either fails), linearization (A, B, C at the point, eigenvalues of A,\n"
    "controllability_rank, observability_rank), flat_outputs (functions, relative_degrees,\n"
    "decoupling_matrix; when the flatness analysis ran, see analyze --help), controllers\n"
    "(u, mode and the law's signals; a law that switches with hysteresis is evaluated as\n"
    "on its first call).\n";

std::string matrix_text(const GiNaC::matrix& M) {
    std::string s = "[";
    for (unsigned i = 0; i < M.rows(); ++i) {
        s += i ? ", [" : "[";
        for (unsigned j = 0; j < M.cols(); ++j) s += (j ? ", " : "") + to_text(M(i, j));
        s += "]";
    }
    return s + "]";
}

std::string lie_label(size_t k) { return k == 0 ? "h" : k == 1 ? "L_f h" : fmt::format("L_f^{} h", k); }

// The flatness analysis as JSON: H_k, chains, flat-output candidates.
json flatness_json(const Compiled& c) {
    json j;
    if (!c.flatness) {
        j["computed"] = false;
        j["diagnostic"] = "not run: no controller uses it (--flatness runs it)";
        return j;
    }
    const FlatnessAnalysis& fa = *c.flatness;
    const lst x = c.model.state_symbols();
    j["computed"] = true;
    j["dimensions"] = fa.dimensions;
    j["H"] = json::array();
    for (const Codistribution& h : fa.H) {
        json basis = json::array();
        for (const OneForm& w : h.basis) basis.push_back(to_text(w, x));
        j["H"].push_back(basis);
    }
    j["chains"] = json::array();
    for (const Chain& ch : fa.chains) j["chains"].push_back({{"length", ch.length}, {"start", to_text(ch.start, x)}});
    j["static_feedback_linearizable"] = fa.static_feedback_linearizable;
    if (!fa.diagnostic.empty()) j["diagnostic"] = fa.diagnostic;
    j["candidates"] = json::array();
    for (const FlatOutputCandidate& cand : fa.candidates) {
        json o;
        o["functions"] = json::array();
        for (const ex& y : cand.outputs) o["functions"].push_back(to_text(y));
        o["relative_degrees"] = cand.relative_degrees;
        o["valid"] = cand.valid;
        o["singular_set"] = json::array();
        for (const SingularFactor& f : cand.singular_set) o["singular_set"].push_back(f.description);
        if (!cand.diagnostic.empty()) o["diagnostic"] = cand.diagnostic;
        j["candidates"].push_back(o);
    }
    return j;
}

void print_flatness(const Compiled& c) {
    std::cout << "\nflatness (H_1 = span{dx}, H_k+1 = {w in H_k : dw/dt in H_k}):\n";
    if (!c.flatness) {
        std::cout << "  not run: no controller uses it (--flatness runs it)\n";
        return;
    }
    const FlatnessAnalysis& fa = *c.flatness;
    const lst x = c.model.state_symbols();
    for (size_t k = 0; k < fa.H.size(); ++k) {
        std::cout << "  H_" << k + 1 << " (dim " << fa.dimensions[k] << ") = span{";
        for (size_t i = 0; i < fa.H[k].basis.size(); ++i) std::cout << (i ? ", " : "") << to_text(fa.H[k].basis[i], x);
        std::cout << "}" << (fa.H[k].integrable ? "" : "  (not integrable)") << "\n";
    }
    if (!fa.static_feedback_linearizable) {
        std::cout << "  " << fa.diagnostic << "\n";
        return;
    }
    for (const Chain& ch : fa.chains) std::cout << "  Brunovsky chain of length " << ch.length << " from " << to_text(ch.start, x) << "\n";
    for (const FlatOutputCandidate& cand : fa.candidates) {
        std::cout << "  flat outputs (";
        for (size_t i = 0; i < cand.outputs.size(); ++i) std::cout << (i ? ", " : "") << to_text(cand.outputs[i]);
        if (cand.outputs.empty()) for (size_t i = 0; i < cand.starts.size(); ++i) std::cout << (i ? ", " : "") << to_text(cand.starts[i], x);
        std::cout << "): relative degrees (";
        for (size_t i = 0; i < cand.relative_degrees.size(); ++i) std::cout << (i ? ", " : "") << cand.relative_degrees[i];
        std::cout << ")";
        if (!cand.valid) std::cout << ", not valid: " << cand.diagnostic;
        else if (cand.singular_set.empty()) std::cout << ", decoupling matrix non-singular everywhere";
        else {
            std::cout << ", singular where ";
            for (size_t i = 0; i < cand.singular_set.size(); ++i) std::cout << (i ? " or " : "") << cand.singular_set[i].description;
        }
        std::cout << "\n";
    }
}

json analysis_json(const Compiled& c) {
    const Model& m = c.model;
    const Derivation& d = c.derivation;
    json j;
    j["model"] = m.name;
    // The derived expressions below use the definitions by name.
    j["definitions"] = json::array();
    for (const auto* list : {&m.definitions, &m.intermediates})
        for (const Definition& def : *list)
            j["definitions"].push_back({{"name", def.name}, {"expression", to_text(definition_expression(def))}});
    j["f"] = json::array();
    for (unsigned i = 0; i < m.f.rows(); ++i) j["f"].push_back(to_text(m.f(i, 0)));
    j["g"] = json::array();
    for (unsigned i = 0; i < m.g.rows(); ++i) {
        json row = json::array();
        for (unsigned k = 0; k < m.g.cols(); ++k) row.push_back(to_text(m.g(i, k)));
        j["g"].push_back(row);
    }
    j["outputs"] = json::array();
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        const OutputDegree& o = d.outputs[i];
        json out;
        out["name"] = d.output_names[i];
        out["relative_degree"] = o.relative_degree ? json(*o.relative_degree) : json(nullptr);
        if (!o.relative_degree) out["diagnostic"] = o.diagnostic;
        const PointDegree& origin = d.at_origin[i];
        out["relative_degree_at_origin"] = origin.relative_degree ? json(*origin.relative_degree) : json(nullptr);
        if (!origin.relative_degree) out["diagnostic_at_origin"] = origin.diagnostic;
        out["lie_f"] = json::array();
        for (const ex& e : o.lie_f) out["lie_f"].push_back(to_text(e));
        out["lg_lf"] = json::array();
        for (const ex& e : o.lg_lf) out["lg_lf"].push_back(to_text(e));
        j["outputs"].push_back(out);
    }
    const Decoupling& dec = d.decoupling;
    if (dec.defined) {
        j["decoupling_matrix"] = json::array();
        for (unsigned r = 0; r < dec.A.rows(); ++r) {
            json row = json::array();
            for (unsigned k = 0; k < dec.A.cols(); ++k) row.push_back(to_text(dec.A(r, k)));
            j["decoupling_matrix"].push_back(row);
        }
        if (dec.A.rows() == dec.A.cols()) j["determinant"] = to_text(dec.determinant);
        j["singular_set"] = json::array();
        for (const SingularFactor& f : dec.singular_set) j["singular_set"].push_back(f.description);
        if (!dec.singular_everywhere && dec.A.rows() == dec.A.cols()) {
            GiNaC::matrix v(dec.A.rows(), 1);
            for (unsigned r = 0; r < dec.A.rows(); ++r) v(r, 0) = GiNaC::realsymbol("v" + std::to_string(r + 1));
            const GiNaC::matrix law = linearizing_law(dec, v);
            json u = json::array();
            for (unsigned r = 0; r < law.rows(); ++r) u.push_back(to_text(law(r, 0)));
            j["linearizing_law"] = u;
        }
    } else {
        j["decoupling_matrix"] = nullptr;
    }
    if (!dec.diagnostic.empty()) j["diagnostic"] = dec.diagnostic;
    const NormalForm& nf = d.normal_form;
    json n;
    n["available"] = nf.available;
    if (!nf.available) n["diagnostic"] = nf.diagnostic;
    else {
        n["coordinates"] = json::array();
        for (size_t i = 0; i < nf.coordinates.size(); ++i)
            n["coordinates"].push_back(to_text(nf.z.op(i)) + " = " + to_text(nf.coordinates[i]));
        n["internal_dynamics"] = json::array();
        n["zero_dynamics"] = json::array();
        for (size_t i = 0; i < nf.internal.size(); ++i) {
            const std::string z = to_text(nf.z.op(nf.linear_part + i));
            n["internal_dynamics"].push_back("d" + z + "/dt = " + to_text(nf.internal[i]));
            n["zero_dynamics"].push_back("d" + z + "/dt = " + to_text(nf.zero_dynamics[i]));
        }
        n["stable"] = nf.stable;
        n["stability"] = nf.stability;
    }
    j["normal_form"] = n;
    j["flatness"] = flatness_json(c);
    return j;
}

void print_analysis(const Compiled& c) {
    const Model& m = c.model;
    const Derivation& d = c.derivation;
    auto names = [](const auto& list) {
        std::string s;
        for (const auto& v : list) s += (s.empty() ? "" : ", ") + v.name;
        return s.empty() ? std::string("none") : s;
    };
    std::cout << "model " << m.name << (m.title.empty() ? "" : ": " + m.title) << "\n";
    std::cout << "states: " << names(m.states) << "; inputs: " << names(m.inputs)
              << "; disturbances: " << names(m.disturbances) << "\n\n";
    for (const Definition& def : m.definitions)
        std::cout << "definition " << def.name << " = " << to_text(definition_expression(def)) << "\n";
    for (const Definition& def : m.intermediates)
        std::cout << "intermediate " << def.name << " = " << to_text(definition_expression(def)) << "\n";
    if (!m.definitions.empty() || !m.intermediates.empty()) std::cout << "\n";
    std::cout << "f(x) = " << matrix_text(m.f) << "\n";
    std::cout << "g(x) = " << matrix_text(m.g) << "\n\n";
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        const OutputDegree& o = d.outputs[i];
        std::cout << "output " << d.output_names[i] << "\n";
        for (size_t k = 0; k < o.lie_f.size(); ++k)
            std::cout << fmt::format("  {:<12} = ", lie_label(k)) << to_text(o.lie_f[k]) << "\n";
        if (o.relative_degree) {
            for (size_t j = 0; j < o.lg_lf.size(); ++j)
                std::cout << fmt::format("  {:<12} = ", fmt::format("L_g{} L_f^{} h", j + 1, *o.relative_degree - 1))
                          << to_text(o.lg_lf[j]) << "\n";
            std::cout << "  relative degree " << *o.relative_degree << "\n";
            const PointDegree& origin = d.at_origin[i];
            if (origin.relative_degree) std::cout << "  at the origin x = 0: relative degree " << *origin.relative_degree << "\n";
            else std::cout << "  at the origin x = 0: " << origin.diagnostic << "\n";
        } else {
            std::cout << "  relative degree: undefined (" << o.diagnostic << ")\n";
        }
    }
    std::cout << "\n";
    const Decoupling& dec = d.decoupling;
    if (dec.defined) {
        std::cout << "decoupling matrix A(x) = " << matrix_text(dec.A) << "\n";
        std::cout << "b(x) = L_f^r h = " << matrix_text(dec.b) << "\n";
        if (dec.A.rows() == dec.A.cols()) std::cout << "det A = " << to_text(dec.determinant) << "\n";
        if (!dec.diagnostic.empty()) std::cout << dec.diagnostic << "\n";
        if (!dec.singular_everywhere && dec.A.rows() == dec.A.cols()) {
            std::cout << "singular set: ";
            if (dec.singular_set.empty()) std::cout << "empty (A is non-singular everywhere)";
            for (size_t i = 0; i < dec.singular_set.size(); ++i)
                std::cout << (i ? "; " : "") << dec.singular_set[i].description;
            std::cout << "\n";
            GiNaC::matrix v(dec.A.rows(), 1);
            for (unsigned r = 0; r < dec.A.rows(); ++r) v(r, 0) = GiNaC::realsymbol("v" + std::to_string(r + 1));
            const GiNaC::matrix law = linearizing_law(dec, v);
            std::cout << "i/o-linearizing law u = A^-1 (v - b):\n";
            for (unsigned r = 0; r < law.rows(); ++r)
                std::cout << "  " << m.inputs[r].name << " = " << to_text(law(r, 0)) << "\n";
        }
    } else {
        std::cout << dec.diagnostic << "\n";
    }
    std::cout << "\n";
    const NormalForm& nf = d.normal_form;
    if (!nf.available) {
        std::cout << nf.diagnostic << "\n";
    } else if (nf.linear_part == m.states.size()) {
        std::cout << "normal form: the relative degrees sum to n = " << m.states.size()
                  << ", no internal dynamics\n";
    } else {
        std::cout << "normal form (relative degrees sum to " << nf.linear_part << " < n = " << m.states.size() << "):\n";
        for (size_t i = 0; i < nf.coordinates.size(); ++i)
            std::cout << "  " << to_text(nf.z.op(i)) << " = " << to_text(nf.coordinates[i]) << "\n";
        std::cout << "  inverse: ";
        for (size_t i = 0; i < nf.inverse.nops(); ++i)
            std::cout << (i ? ", " : "") << to_text(nf.inverse.op(i).op(0)) << " = " << to_text(nf.inverse.op(i).op(1));
        std::cout << "\ninternal dynamics under the linearizing law (dz/dt = v for the linear part):\n";
        for (size_t i = 0; i < nf.internal.size(); ++i)
            std::cout << "  d" << to_text(nf.z.op(nf.linear_part + i)) << "/dt = " << to_text(nf.internal[i]) << "\n";
        std::cout << "zero dynamics (outputs held at 0, v = 0):\n";
        for (size_t i = 0; i < nf.zero_dynamics.size(); ++i)
            std::cout << "  d" << to_text(nf.z.op(nf.linear_part + i)) << "/dt = " << to_text(nf.zero_dynamics[i]) << "\n";
        std::cout << nf.stability << "\n";
    }
    print_flatness(c);
}

// "a=1,b=2" -> pairs; a malformed item is a usage error.
std::vector<std::pair<std::string, double>> assignments(const std::string& text, const std::string& flag) {
    std::vector<std::pair<std::string, double>> out;
    std::map<std::string, std::string> seen;  // name -> the item that gave it
    size_t start = 0;
    while (start <= text.size()) {
        const size_t comma = text.find(',', start);
        const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
        const size_t eq = item.find('=');
        if (eq == std::string::npos || eq == 0) throw UsageError(flag + ": expected name=value, got `" + item + "`");
        // strtod, not stod: stod refuses a subnormal (1e-310) as out of
        // range, although it is a double, as the spec reader reads it.
        const std::string number = item.substr(eq + 1);
        char* end = nullptr;
        const double v = std::strtod(number.c_str(), &end);
        if (number.empty() || end != number.c_str() + number.size() || !std::isfinite(v))
            throw UsageError(flag + ": `" + number + "` is not a finite number (in `" + item + "`)");
        out.emplace_back(item.substr(0, eq), v);
        // Taking the last of two values would hide a typo in a long list.
        const auto [earlier, first_time] = seen.emplace(item.substr(0, eq), item);
        if (!first_time)
            throw UsageError(flag + ": `" + earlier->first + "` is given twice (`" + earlier->second + "` and `" + item + "`)");
        if (comma == std::string::npos) break;
        start = comma + 1;
    }
    return out;
}

json number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// The plant linearised at the point: A = d(dx/dt)/dx, B = g(x), C = dh/dx
// (what an EKF or an MPC needs), the eigenvalues of A, and the numerical
// ranks of the controllability and observability matrices [B AB ...] and
// [C; CA; ...] (Eigen's FullPivLU after scaling each matrix to its largest
// entry; a rank is null where a number has no value at the point).
template <typename Value>
json linearization_json(const Model& m, const Value& value) {
    const unsigned n = static_cast<unsigned>(m.states.size()), k = static_cast<unsigned>(m.inputs.size()),
                   o = static_cast<unsigned>(m.outputs.size());
    GiNaC::matrix rates(n, 1), h(o ? o : 1, 1);
    for (unsigned i = 0; i < n; ++i) rates(i, 0) = m.rate(i, 0);
    for (unsigned i = 0; i < o; ++i) h(i, 0) = m.outputs[i].expr;
    const GiNaC::matrix dA = jacobian(rates, m.state_symbols()), dC = jacobian(h, m.state_symbols());
    Eigen::MatrixXd A(n, n), B(n, k), C(o, n);
    bool finite = true;
    auto entry = [&](const GiNaC::ex& e) {
        const double v = value(e);
        finite = finite && std::isfinite(v);
        return v;
    };
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < n; ++j) A(i, j) = entry(dA(i, j));
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < k; ++j) B(i, j) = entry(m.g(i, j));
    for (unsigned i = 0; i < o; ++i)
        for (unsigned j = 0; j < n; ++j) C(i, j) = entry(dC(i, j));
    auto rows = [](const Eigen::MatrixXd& M) {
        json out = json::array();
        for (Eigen::Index i = 0; i < M.rows(); ++i) {
            json row = json::array();
            for (Eigen::Index j = 0; j < M.cols(); ++j) row.push_back(number(M(i, j)));
            out.push_back(row);
        }
        return out;
    };
    json l;
    l["A"] = rows(A);
    l["B"] = rows(B);
    l["C"] = rows(C);
    l["eigenvalues"] = json::array();
    l["controllability_rank"] = nullptr;
    l["observability_rank"] = nullptr;
    if (!finite || n == 0) return l;
    const Eigen::VectorXcd eigenvalues = A.eigenvalues();
    for (Eigen::Index i = 0; i < eigenvalues.size(); ++i)
        l["eigenvalues"].push_back(json::array({eigenvalues(i).real(), eigenvalues(i).imag()}));
    auto rank = [](Eigen::MatrixXd M) {
        const double scale = M.cwiseAbs().maxCoeff();
        if (!(scale > 0)) return Eigen::Index(0);
        M /= scale;
        return Eigen::FullPivLU<Eigen::MatrixXd>(M).rank();
    };
    Eigen::MatrixXd controllability(n, n * k), observability(n * o, n);
    Eigen::MatrixXd AkB = B, CAk = C;
    for (unsigned i = 0; i < n; ++i) {
        if (k) controllability.middleCols(i * k, k) = AkB;
        if (o) observability.middleRows(i * o, o) = CAk;
        AkB = A * AkB;
        CAk = CAk * A;
    }
    l["controllability_rank"] = k ? rank(controllability) : 0;
    l["observability_rank"] = o ? rank(observability) : 0;
    return l;
}

int run_eval(const Compiled& c, const std::string& at, const std::string& set, bool as_json) {
    const Model& m = c.model;
    std::map<std::string, double> values;
    for (const State& x : m.states) values[x.name] = 0;
    for (const Variable& v : m.inputs) values[v.name] = 0;
    for (const Variable& v : m.disturbances) values[v.name] = 0;
    std::map<std::string, double> params;
    for (const Parameter& p : m.parameters) params[p.name] = p.value;
    if (!at.empty())
        for (const auto& [k, v] : assignments(at, "--at")) {
            if (!values.count(k)) {
                if (params.count(k)) throw UsageError("--at: `" + k + "` is a parameter: give it with --set");
                throw UsageError("--at: unknown state, input or disturbance `" + k + "`");
            }
            values[k] = v;
        }
    if (!set.empty())
        for (const auto& [k, v] : assignments(set, "--set")) {
            if (!params.count(k)) {
                if (values.count(k)) throw UsageError("--set: `" + k + "` is not a parameter: give it with --at");
                throw UsageError("--set: unknown parameter `" + k + "`");
            }
            params[k] = v;
        }
    // numeric_of: a subnormal value is a GiNaC number only as a rational.
    lst parameters;
    for (const Parameter& p : m.parameters) parameters.append(p.symbol == numeric_of(params[p.name]));
    if (const auto undefined = undefined_with(m, parameters))
        throw SpecError(undefined->where, undefined->owner + ": " + describe(*undefined) + " (given with --set)");
    lst point = parameters;
    for (const State& x : m.states) point.append(x.symbol == numeric_of(values[x.name]));
    for (const Variable& v : m.inputs) point.append(v.symbol == numeric_of(values[v.name]));
    for (const Variable& v : m.disturbances) point.append(v.symbol == numeric_of(values[v.name]));
    auto value = [&](const ex& e) {
        try {
            return to_double(e, point);
        } catch (const std::exception&) {
            return std::nan("");
        }
    };

    json j;
    j["model"] = m.name;
    // The values of the definitions the derived expressions are written with.
    j["definitions"] = json::object();
    for (const auto* list : {&m.definitions, &m.intermediates})
        for (const Definition& def : *list) j["definitions"][def.name] = number(value(def.expr));
    j["f"] = json::array();
    for (unsigned i = 0; i < m.f.rows(); ++i) j["f"].push_back(number(value(m.f(i, 0))));
    j["g"] = json::array();
    for (unsigned i = 0; i < m.g.rows(); ++i) {
        json row = json::array();
        for (unsigned k = 0; k < m.g.cols(); ++k) row.push_back(number(value(m.g(i, k))));
        j["g"].push_back(row);
    }
    const Derivation& d = c.derivation;
    j["outputs"] = json::array();
    for (size_t i = 0; i < d.outputs.size(); ++i) {
        const OutputDegree& o = d.outputs[i];
        json out;
        out["name"] = d.output_names[i];
        const PointDegree here = relative_degree_at(o, point);
        out["relative_degree"] = here.relative_degree ? json(*here.relative_degree) : json(nullptr);
        if (!here.relative_degree) out["diagnostic"] = here.diagnostic;
        out["lie_f"] = json::array();
        for (const ex& e : o.lie_f) out["lie_f"].push_back(number(value(e)));
        out["lg_lf"] = json::array();
        for (const ex& e : o.lg_lf) out["lg_lf"].push_back(number(value(e)));
        j["outputs"].push_back(out);
    }
    if (d.decoupling.defined) {
        j["decoupling_matrix"] = json::array();
        for (unsigned r = 0; r < d.decoupling.A.rows(); ++r) {
            json row = json::array();
            for (unsigned k = 0; k < d.decoupling.A.cols(); ++k) row.push_back(number(value(d.decoupling.A(r, k))));
            j["decoupling_matrix"].push_back(row);
        }
    } else {
        j["decoupling_matrix"] = nullptr;
    }
    // What analyze says of the decoupling matrix, so that a matrix of zeros
    // (or none) at this point is not read as a singular point only.
    j["decoupling"] = json::object();
    j["decoupling"]["defined"] = d.decoupling.defined;
    j["decoupling"]["singular_everywhere"] = d.decoupling.singular_everywhere;
    if (!d.decoupling.diagnostic.empty()) j["decoupling"]["diagnostic"] = d.decoupling.diagnostic;
    j["linearization"] = linearization_json(m, value);
    j["flat_outputs"] = json::array();
    const std::vector<FlatOutputCandidate> none;
    for (const FlatOutputCandidate& cand : c.flatness ? c.flatness->candidates : none) {
        if (!cand.valid) continue;
        json o;
        o["functions"] = json::array();
        for (const ex& y : cand.outputs) o["functions"].push_back(to_text(y));
        o["relative_degrees"] = cand.relative_degrees;
        o["decoupling_matrix"] = json::array();
        for (unsigned r = 0; r < cand.decoupling.rows(); ++r) {
            json row = json::array();
            for (unsigned k = 0; k < cand.decoupling.cols(); ++k) row.push_back(number(value(cand.decoupling(r, k))));
            o["decoupling_matrix"].push_back(row);
        }
        j["flat_outputs"].push_back(o);
    }
    j["controllers"] = json::object();
    for (const Law& law : c.laws) {
        lst full = point;
        for (const LawParameter& p : law.parameters) full.append(p.symbol == numeric_of(p.value));
        // A law that remembers its mode is evaluated as on its first call.
        if (law.remembers_mode) full.append(law.previous_mode == static_cast<int>(law.initial_mode));
        json cj;
        try {
            const LawValue lv = evaluate(law, full);
            cj["u"] = json::array();
            for (double u : lv.outputs) cj["u"].push_back(number(u));
            cj["mode"] = law.modes[lv.mode].name;
            for (size_t s = 0; s < law.signals.size(); ++s) cj[law.signals[s].name] = number(lv.signals[s]);
        } catch (const std::exception& e) {
            cj["u"] = nullptr;
            cj["diagnostic"] = std::string("cannot evaluate here: ") + e.what();
        }
        j["controllers"][law.name] = cj;
    }
    if (as_json) {
        std::cout << j.dump(2) << "\n";
        return 0;
    }
    std::cout << "model " << m.name << " at";
    for (const auto& [k, v] : values) std::cout << " " << k << "=" << v;
    std::cout << "\n";
    auto list = [](const json& a) {
        std::string s = "[";
        for (size_t i = 0; i < a.size(); ++i) s += (i ? ", " : "") + a[i].dump();
        return s + "]";
    };
    std::cout << "f = " << list(j["f"]) << "\ng = " << j["g"].dump() << "\n";
    for (const json& o : j["outputs"]) {
        std::cout << "output " << o["name"].get<std::string>() << ": relative degree "
                  << (o["relative_degree"].is_null() ? "undefined (" + o["diagnostic"].get<std::string>() + ")"
                                                      : o["relative_degree"].dump())
                  << "\n  lie_f = " << list(o["lie_f"]) << "\n  lg_lf = " << list(o["lg_lf"]) << "\n";
    }
    std::cout << "decoupling matrix = " << j["decoupling_matrix"].dump() << "\n";
    if (j["decoupling"].contains("diagnostic")) std::cout << "  " << j["decoupling"]["diagnostic"].get<std::string>() << "\n";
    const json& l = j["linearization"];
    std::cout << "linearization: A = " << l["A"].dump() << ", B = " << l["B"].dump() << ", C = " << l["C"].dump()
              << "\n  eigenvalues of A = " << l["eigenvalues"].dump() << ", controllability rank "
              << l["controllability_rank"].dump() << ", observability rank " << l["observability_rank"].dump() << " of "
              << m.states.size() << "\n";
    for (const auto& [name, cj] : j["controllers"].items()) std::cout << "controller " << name << ": " << cj.dump() << "\n";
    return 0;
}

// How a child that compiled a spec ended, when it neither succeeded nor said
// why it failed: killed by a signal (a stack overflow is SIGSEGV, the kernel's
// out-of-memory killer sends SIGKILL), or an exit code the child does not use.
std::string how_the_child_ended(int status) {
    if (WIFSIGNALED(status)) {
        const int signal = WTERMSIG(status);
        const char* abbreviation = sigabbrev_np(signal);
        return fmt::format("was killed by signal {} ({})", signal,
                           abbreviation ? std::string("SIG") + abbreviation : std::string(strsignal(signal)));
    }
    return fmt::format("exited with code {}", WEXITSTATUS(status));
}

// The files of one spec, compiled in a child process: every spec starts
// from the same GiNaC state. GiNaC numbers its symbols in the order they are
// made and orders terms by those numbers, so a spec compiled after another
// in the same process could print differently than alone. The child reports
// a bad spec on stderr itself (exit code 1); a child that dies without a word
// is reported here. Either way this returns nothing.
std::optional<std::vector<std::pair<std::string, std::string>>> files_in_own_process(const std::string& spec) {
    std::cout.flush();
    int channel[2];
    if (pipe(channel) != 0) return generated_files(compile_spec(spec));
    const pid_t child = fork();
    if (child < 0) {
        close(channel[0]), close(channel[1]);
        return generated_files(compile_spec(spec));
    }
    if (child == 0) {
        close(channel[0]);
        int code = 0;
        std::string bytes;
        try {
            for (const auto& [path, text] : generated_files(compile_spec(spec)))
                bytes += std::to_string(path.size()) + " " + std::to_string(text.size()) + "\n" + path + text;
        } catch (const SpecError& e) {
            std::cerr << e.what() << "\n";
            code = 1;
        } catch (const std::exception& e) {
            std::cerr << "ctrlgen: internal error: " << e.what() << "\n";
            code = 1;
        }
        for (size_t at = 0; at < bytes.size();) {
            const ssize_t n = write(channel[1], bytes.data() + at, bytes.size() - at);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) {
                std::cerr << "ctrlgen: internal error: " << spec << ": cannot pass the generated files to the parent process: "
                          << std::strerror(errno) << "\n";
                _exit(1);
            }
            at += static_cast<size_t>(n);
        }
        close(channel[1]);
        _exit(code);
    }
    close(channel[1]);
    std::string bytes;
    char buffer[65536];
    for (ssize_t n; (n = read(channel[0], buffer, sizeof buffer)) > 0;) bytes.append(buffer, static_cast<size_t>(n));
    close(channel[0]);
    int status = 0;
    while (waitpid(child, &status, 0) < 0 && errno == EINTR) {
    }
    if (WIFEXITED(status) && WEXITSTATUS(status) == 1) return std::nullopt;  // the child said why
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::cerr << "ctrlgen: internal error: " << spec << ": the process that compiled it " << how_the_child_ended(status)
                  << "\n";
        return std::nullopt;
    }
    std::vector<std::pair<std::string, std::string>> files;
    for (size_t at = 0; at < bytes.size();) {
        const size_t line = bytes.find('\n', at);
        const size_t space = bytes.find(' ', at);
        const size_t path_size = std::stoul(bytes.substr(at, space - at)), text_size = std::stoul(bytes.substr(space + 1, line - space - 1));
        files.push_back({bytes.substr(line + 1, path_size), bytes.substr(line + 1 + path_size, text_size)});
        at = line + 1 + path_size + text_size;
    }
    return files;
}

struct GenerateArguments {
    std::string out = "generated";
    std::vector<std::string> specs;
};

GenerateArguments generate_arguments(const std::vector<std::string>& args) {
    GenerateArguments parsed;
    bool out_given = false;
    for (size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "-o") {
            if (i + 1 >= args.size()) throw UsageError("generate: -o needs a directory");
            // Taking the last of two would write somewhere the reader of the command line does not expect.
            if (out_given)
                throw UsageError("generate: -o is given twice (`" + parsed.out + "` and `" + args[i + 1] +
                                 "`): one invocation writes into one directory");
            parsed.out = args[++i];
            out_given = true;
        } else if (!args[i].empty() && args[i][0] == '-') {
            throw UsageError("generate: unknown option `" + args[i] + "`");
        } else {
            parsed.specs.push_back(args[i]);
        }
    }
    if (parsed.specs.empty()) throw UsageError("generate: no SPEC given");
    std::error_code ec;
    if (std::filesystem::exists(parsed.out, ec) && !std::filesystem::is_directory(parsed.out, ec))
        throw UsageError("generate: -o `" + parsed.out + "` is a file, not a directory");
    return parsed;
}

// The specs without the repetitions of one file (`generate a.toml a.toml`, or
// the same file by two paths): compiled once, written once.
std::vector<std::string> distinct_files(const std::vector<std::string>& specs) {
    std::vector<std::string> distinct;
    for (const std::string& spec : specs) {
        bool repeated = false;
        for (const std::string& earlier : distinct) {
            std::error_code ec;
            repeated = repeated || earlier == spec || std::filesystem::equivalent(earlier, spec, ec);
        }
        if (!repeated) distinct.push_back(spec);
    }
    return distinct;
}

// Two specs of one model name would write one folder DIR/NAME/, the second
// overwriting part of the first: a SpecError at the second spec's `name`.
void check_distinct_models(const std::vector<std::string>& specs, const std::vector<ModelFiles>& models,
                           const std::string& out) {
    for (size_t i = 0; i < models.size(); ++i)
        for (size_t k = 0; k < i; ++k)
            if (models[i].name == models[k].name)
                throw SpecError(model_name_location(specs[i]),
                                "key `name`: the model `" + models[i].name + "` is also the model of " +
                                    model_name_location(specs[k]).str() + ": both would be written to " +
                                    (std::filesystem::path(out) / models[i].name).string() +
                                    "/ (rename one, or generate them into different -o directories)");
}

// Compiles every spec (each in its own process), then writes all their files
// or, when one spec fails, none.
int run_generate(const GenerateArguments& arguments) {
    const std::vector<std::string> specs = distinct_files(arguments.specs);
    std::vector<ModelFiles> models;
    for (const auto& s : specs) {
        const std::optional<std::vector<std::pair<std::string, std::string>>> one = files_in_own_process(s);
        if (!one) return 1;  // said why
        models.push_back({one->front().first.substr(0, one->front().first.find('/')), *one});
    }
    check_distinct_models(specs, models, arguments.out);
    const WriteResult result = write_model_files(models, arguments.out);
    for (const std::string& path : result.written) std::cout << path << "\n";
    for (const std::string& path : result.removed)
        std::cerr << "ctrlgen: removed " << path << ": written by an earlier run, no longer generated from the spec\n";
    return 0;
}

int run(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.empty()) throw UsageError("no verb given");
    const std::string verb = args[0];
    args.erase(args.begin());
    if (verb == "--help" || verb == "-h" || verb == "help") {
        std::cout << kUsage;
        return 0;
    }
    if (verb == "--version" || verb == "version") {
        std::cout << "ctrlgen " << CTRLGEN_VERSION << "\n";
        return 0;
    }
    auto wants_help = [&] {
        for (const auto& a : args)
            if (a == "--help" || a == "-h") return true;
        return false;
    };
    if (verb == "generate") {
        if (wants_help()) return std::cout << kGenerateHelp, 0;
        return run_generate(generate_arguments(args));
    }
    if (verb == "analyze") {
        if (wants_help()) return std::cout << kAnalyzeHelp, 0;
        bool as_json = false;
        CompileOptions options;
        std::vector<std::string> specs;
        for (const auto& a : args) {
            if (a == "--json") as_json = true;
            else if (a == "--flatness") options.flatness = true;
            else if (!a.empty() && a[0] == '-') throw UsageError("analyze: unknown option `" + a + "`");
            else specs.push_back(a);
        }
        if (specs.size() != 1) throw UsageError("analyze: give exactly one SPEC");
        const Compiled c = compile_spec(specs[0], options);
        if (as_json) std::cout << analysis_json(c).dump(2) << "\n";
        else print_analysis(c);
        return 0;
    }
    if (verb == "eval") {
        if (wants_help()) return std::cout << kEvalHelp, 0;
        bool as_json = false;
        CompileOptions options;
        std::optional<std::string> at, set;
        std::vector<std::string> specs;
        for (size_t i = 0; i < args.size(); ++i) {
            if (args[i] == "--json") as_json = true;
            else if (args[i] == "--flatness") options.flatness = true;
            else if (args[i] == "--at" || args[i] == "--set") {
                if (i + 1 >= args.size()) throw UsageError("eval: " + args[i] + " needs name=value,...");
                std::optional<std::string>& value = args[i] == "--at" ? at : set;
                if (value)
                    throw UsageError("eval: " + args[i] + " is given twice: give all its values in one " + args[i] +
                                     " name=value,...");
                value = args[i + 1];
                ++i;
            } else if (!args[i].empty() && args[i][0] == '-') throw UsageError("eval: unknown option `" + args[i] + "`");
            else specs.push_back(args[i]);
        }
        if (specs.size() != 1) throw UsageError("eval: give exactly one SPEC");
        if (!at || at->empty()) throw UsageError("eval: --at is required (states not given are 0: write --at x1=0 for the origin)");
        const Compiled c = compile_spec(specs[0], options);
        return run_eval(c, *at, set.value_or(""), as_json);
    }
    throw UsageError("unknown verb `" + verb + "`");
}

}  // namespace

// The printed form depends on the expressions only, not on GiNaC's term
// order (which follows addresses, and so the build and the run): the
// generator runs with address randomisation as it comes, and
// tests/test_determinism.cpp checks that every run and build writes the
// same bytes.
int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const UsageError& e) {
        std::cerr << "ctrlgen: " << e.what() << "\n" << kUsage;
        return 2;
    } catch (const SpecError& e) {
        std::cerr << e.what() << "\n";
        return 1;
    } catch (const OutputError& e) {
        std::cerr << "ctrlgen: " << e.what() << "\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "ctrlgen: internal error: " << e.what() << "\n";
        return 1;
    }
}
