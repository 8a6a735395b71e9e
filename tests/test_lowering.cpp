// lower/: the lowered program computes the Law. Every law of specs/ is
// lowered, and every path through its evaluate(), control() (both variants:
// with the parameter-only coefficients computed and read from k) and
// controller_rates() is read back as expressions (lower/lift.hpp) and
// compared with the Law's own expressions at random points: the round trip
// Law -> program -> expressions, without compiling any code. And the
// lowering's decisions are asserted as operation counts of the program.
#include "lower/block_lowering.hpp"
#include "lower/law_body.hpp"
#include "lower/lift.hpp"
#include "lower/lower.hpp"
#include "lower/support.hpp"
#include "pipeline.hpp"
#include "support.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iterator>
#include <set>
#include <random>

using namespace GiNaC;
using namespace ctrlgen;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> spec_files() {
    std::vector<std::string> files;
    for (const auto& entry : fs::directory_iterator(std::string(CTRLGEN_SOURCE_DIR) + "/specs"))
        if (entry.path().extension() == ".toml") files.push_back(entry.path().string());
    std::sort(files.begin(), files.end());
    return files;
}

// Where the program reads each of the Law's symbols.
std::map<std::string, ex> places(const Model& model, const Law& law) {
    std::map<std::string, ex> at;
    for (const Parameter& p : model.parameters) at["p." + p.name] = p.symbol;
    for (const LawParameter& p : law.parameters) at["c." + p.name] = p.symbol;
    const std::string measured = law.reads_outputs ? "y" : "x";
    for (size_t i = 0; i < law.measurements.size(); ++i) at[fmt::format("{}[{}]", measured, i)] = law.measurements[i].symbol;
    for (const ControllerState& z : law.states) at["memory." + z.name] = z.symbol;
    for (const Reference& r : law.references)
        for (size_t k = 0; k < r.derivatives.size(); ++k) at[fmt::format("r.{}[{}]", r.output, k)] = r.derivatives[k];
    at["memory.mode"] = law.previous_mode;
    return at;
}

// Random values for every symbol of the law (away from 0, both signs for the measurements).
lst random_point(const Model& model, const Law& law, std::mt19937& rng) {
    std::uniform_real_distribution<double> magnitude(0.3, 1.7);
    lst point;
    auto add = [&](const ex& s, bool any_sign) {
        const double v = magnitude(rng) * (any_sign && rng() % 2 ? -1 : 1);
        point.append(s == numeric_of(v));
    };
    for (const Parameter& p : model.parameters) add(p.symbol, false);
    for (const LawParameter& p : law.parameters) add(p.symbol, false);
    for (const Variable& v : law.measurements) add(v.symbol, true);
    for (const ControllerState& z : law.states) add(z.symbol, true);
    for (const Reference& r : law.references)
        for (const realsymbol& d : r.derivatives) add(d, true);
    for (const realsymbol& u : law.plant_input_symbols) add(u, true);
    return point;
}

// The value of e at the point, when it is a finite real number.
std::optional<double> value_at(const ex& e, const lst& point) {
    try {
        const ex v = e.subs(point).evalf();
        if (!is_a<numeric>(v) || !ex_to<numeric>(v).is_real()) return std::nullopt;
        const double d = ex_to<numeric>(v).to_double();
        return std::isfinite(d) ? std::optional<double>(d) : std::nullopt;
    } catch (const std::exception&) {
        return std::nullopt;
    }
}

// `program` (lifted) and `law` agree at the point, to 1e-9 of their size.
void expect_equal(const ex& program, const ex& law, const lst& point, const std::string& what) {
    const auto a = value_at(program, point), b = value_at(law, point);
    if (!a || !b) return;  // a singular point of both (a random point on a band's edge): no comparison
    EXPECT_NEAR(*a, *b, 1e-9 * std::max({1.0, std::abs(*a), std::abs(*b)})) << what;
}

struct LawCheck {
    const Model& model;
    const Law& law;
    const lower::Module& module;
    lst signals, folded;

    ex expected(const ex& e) const { return e.subs(signals).subs(folded); }

    // Every path of `f` that ends in one of the law's modes computes that mode's inputs and, in an Output, the signals.
    int check_body(const lower::Function& f, const std::map<std::string, ex>& at, const lst& point) const {
        int compared = 0;
        for (const lower::LiftedPath& path : lower::lift_paths(module.expressions, f.body, at)) {
            for (const Mode& mode : law.modes) {
                if (path.mode != mode.name) continue;
                for (size_t j = 0; j < mode.outputs.size(); ++j) {
                    const auto u = path.values.find(fmt::format("out.u[{}]", j));
                    EXPECT_NE(u, path.values.end()) << f.name << " mode " << mode.name;
                    if (u == path.values.end()) continue;
                    expect_equal(u->second, expected(mode.outputs[j]), point, law.name + " " + f.name + " " + f.variant + " mode " + mode.name);
                    ++compared;
                }
                if (f.name != "evaluate") continue;
                for (const Signal& sig : law.signals) {
                    if (!sig.in_output) continue;
                    const auto s = path.values.find("out." + sig.name);
                    if (s != path.values.end()) expect_equal(s->second, expected(sig.expr), point, law.name + " signal " + sig.name);
                }
            }
        }
        return compared;
    }
};

// `at` and the coefficients read from k: what coefficients(p, c) computes.
std::map<std::string, ex> with_coefficients(const lower::Module& module, const std::map<std::string, ex>& at) {
    std::map<std::string, ex> with_k = at;
    for (const lower::Function& f : module.functions)
        if (f.name == "coefficients")
            for (const lower::LiftedPath& path : lower::lift_paths(module.expressions, f.body, at))
                for (const auto& [key, value] : path.values)
                    if (key.rfind("k.", 0) == 0) with_k[key] = value;
    return with_k;
}

std::vector<std::string> argument_names(const lower::Function& f, bool with_k) {
    std::vector<std::string> names;
    for (const lower::Argument& a : f.arguments)
        if (with_k || a.name != "k") names.push_back(a.name);
    return names;
}

// The function whose body computes `f`: f itself, or the twin f forwards to. Without k, f may compute
// k = coefficients(p, c) and return f(k, <its arguments>); with k, it may return f(<its arguments but k>).
// Either call must pass f's arguments on in order, to a function of the other variant that takes them.
const lower::Function& computing(const lower::Module& module, const lower::Function& f) {
    const lower::ExprPool& pool = module.expressions;
    const bool with_k = f.variant == "coefficients";
    const size_t lead = with_k ? 0 : 1;  // the statement before the call: k = coefficients(p, c)
    if (f.body.size() != lead + 1 || f.body[lead].kind != lower::Statement::Kind::ret || !f.body[lead].value ||
        pool[*f.body[lead].value].kind != lower::Expr::Kind::invoke)
        return f;
    if (!with_k) {
        const lower::Statement& declare = f.body[0];
        EXPECT_EQ(declare.kind, lower::Statement::Kind::declare);
        EXPECT_EQ(declare.name, "k");
        EXPECT_TRUE(declare.value && pool[*declare.value].kind == lower::Expr::Kind::invoke);
        if (!declare.value || pool[*declare.value].kind != lower::Expr::Kind::invoke) return f;
        const lower::Expr& k = pool[*declare.value];
        EXPECT_EQ(k.name, "coefficients");
        std::vector<std::string> read;
        for (lower::ExprId a : k.args) read.push_back(lower::place_key(pool[a].place));
        EXPECT_EQ(read, (std::vector<std::string>{"p", "c"}));
    }
    const lower::Expr& call = pool[*f.body[lead].value];
    EXPECT_EQ(call.name, f.name);
    std::vector<std::string> passed;
    for (lower::ExprId a : call.args) passed.push_back(lower::place_key(pool[a].place));
    std::vector<std::string> wanted = argument_names(f, false);
    if (!with_k) wanted.insert(wanted.begin(), "k");
    EXPECT_EQ(passed, wanted) << f.name;
    for (const lower::Function& g : module.functions)
        if (g.name == f.name && g.variant == (with_k ? "" : "coefficients") && !g.forwarding && argument_names(g, true) == wanted)
            return g;
    ADD_FAILURE() << f.name << " " << f.variant << " forwards to no twin that takes its arguments";
    return f;
}

// Every form of the two variants' bodies.
using Bodies = lower::LoweringOptions::Bodies;
lower::LoweringOptions form(Bodies bodies) {
    lower::LoweringOptions options;
    options.bodies = bodies;
    return options;
}
const lower::LoweringOptions kForms[] = {form(Bodies::both), form(Bodies::plain_forwards), form(Bodies::k_forwards),
                                         form(Bodies::by_rule)};

// Whether `form` makes `f` forward to its twin (by_rule: the calls with k of a law without coefficients).
bool forwards_in(const lower::LoweringOptions& form, const lower::Function& f, const lower::Module& module) {
    const bool with_k = f.variant == "coefficients";
    switch (form.bodies) {
        case Bodies::both: return false;
        case Bodies::plain_forwards: return !with_k;
        case Bodies::k_forwards: return with_k;
        case Bodies::by_rule: break;
    }
    for (const lower::Record& r : module.records)
        if (r.name == "Coefficients") return with_k && r.fields.empty();
    return false;
}

}  // namespace

TEST(Lowering, EveryLawsProgramComputesTheLawOnEveryPath) {
    std::mt19937 rng(24);
    int modules = 0, compared = 0;
    for (const std::string& file : spec_files()) {
        const Compiled compiled = compile_spec(file);
        for (const Law& law : compiled.laws) {
            for (const lower::LoweringOptions& form : kForms) {
                const lower::Module module = lower::lower_law(compiled.model, law, form);
                LawCheck check{compiled.model, law, module, lower::signal_expressions(law), lower::folded_constants(compiled.model)};
                const std::map<std::string, ex> at = places(compiled.model, law), with_k = with_coefficients(module, at);
                const lst point = random_point(compiled.model, law, rng);
                int here = 0;
                for (const lower::Function& f : module.functions)
                    if (!f.forwarding && (f.name == "evaluate" || f.name == "control")) {
                        const lower::Function& body = computing(module, f);
                        EXPECT_EQ(&body != &f, forwards_in(form, f, module)) << law.name << " " << f.name << " " << f.variant;
                        here += check.check_body(body, body.variant.empty() ? at : with_k, point);
                    }
                EXPECT_GE(here, 4 * static_cast<int>(law.plant_inputs.size())) << file << " " << law.name;  // 2 functions, 2 variants
                compared += here;
                ++modules;
            }
        }
    }
    EXPECT_GE(modules, 160);  // 40 laws, each in every form
    EXPECT_GE(compared, 1600);
}

TEST(Lowering, ControllerRatesAreTheStatesDerivatives) {
    std::mt19937 rng(7);
    int checked = 0;
    for (const std::string& file : spec_files()) {
        const Compiled compiled = compile_spec(file);
        for (const Law& law : compiled.laws) {
            if (law.states.empty()) continue;
            for (const lower::LoweringOptions& form : kForms) {
                const lower::Module module = lower::lower_law(compiled.model, law, form);
                std::map<std::string, ex> at = places(compiled.model, law);
                for (size_t i = 0; i < law.states.size(); ++i) at[fmt::format("z[{}]", i)] = law.states[i].symbol;
                for (size_t j = 0; j < law.plant_input_symbols.size(); ++j) at[fmt::format("u[{}]", j)] = law.plant_input_symbols[j];
                const std::map<std::string, ex> with_k = with_coefficients(module, at);
                const lst signals = lower::signal_expressions(law), folded = lower::folded_constants(compiled.model);
                const lst point = random_point(compiled.model, law, rng);
                for (const lower::Function& f : module.functions) {
                    if (f.name != "controller_rates" || f.forwarding) continue;
                    const lower::Function& body = computing(module, f);
                    EXPECT_EQ(&body != &f, forwards_in(form, f, module)) << law.name << " controller_rates " << f.variant;
                    const auto paths = lower::lift_paths(module.expressions, body.body, body.variant.empty() ? at : with_k);
                    ASSERT_EQ(paths.size(), 1u);
                    for (size_t i = 0; i < law.states.size(); ++i) {
                        expect_equal(paths[0].values.at(fmt::format("out[{}]", i)), law.states[i].derivative.subs(signals).subs(folded),
                                     point, law.name + " rate of " + law.states[i].name);
                        ++checked;
                    }
                }
            }
        }
    }
    EXPECT_GE(checked, 160);  // both variants, every form
}

// The lowering's decisions, asserted as operation counts of the program (not as C++ text).
namespace {

struct Lowered {
    lower::ExprPool pool;
    lower::Block statements;
    lower::ExprId root = 0;
};

// The graph of these tests: states x and y, parameters a, b and k.
ExpressionGraph test_graph() {
    return ExpressionGraph({{"x", "x[0]"}, {"y", "x[1]"}, {"a", "p.a"}, {"b", "p.b"}, {"k", "p.k"}}, {}, {"a", "b", "k"});
}

Lowered lowered(const ex& e) {
    ExpressionGraph graph = test_graph();
    Lowered out;
    const int id = graph.add(e);
    LoweringBlock block(graph, out.pool);
    block.plan({id});
    out.root = block.expression(id);
    out.statements = block.take_statements();
    return out;
}

lower::OperationCounts counts(const Lowered& l) {
    lower::OperationCounts c = lower::count_operations(l.pool, l.statements);
    c += lower::count_operations(l.pool, l.root);
    return c;
}

const realsymbol x("x"), y("y"), a("a"), b("b"), k("k");

}  // namespace

TEST(Lowering, IntegerPowersAreProductsAndRepeatedSquares) {
    EXPECT_EQ(counts(lowered(pow(x, 3))).multiplications, 2);
    EXPECT_EQ(counts(lowered(pow(x, 3))).calls, 0);  // no pow
    const lower::OperationCounts inverse_square = counts(lowered(pow(x, -2)));
    EXPECT_EQ(inverse_square.multiplications, 1);
    EXPECT_EQ(inverse_square.divisions, 1);
    // x^13 = x * x^4 * x^8: three squarings (temporaries), two products.
    const Lowered thirteen = lowered(pow(x, 13));
    EXPECT_EQ(thirteen.statements.size(), 3u);
    EXPECT_EQ(counts(thirteen).multiplications, 5);
    // x^1000: 9 squarings and 5 more products, no call.
    const lower::OperationCounts big = counts(lowered(pow(x, 1000)));
    EXPECT_EQ(big.multiplications, 14);
    EXPECT_EQ(big.calls, 0);
}

TEST(Lowering, SharedSubexpressionsAreComputedOnce) {
    const ex shared = sin(x + y);
    const Lowered l = lowered(shared * shared + 2 * shared);
    ASSERT_EQ(l.statements.size(), 1u);  // sin(x + y) once
    EXPECT_EQ(counts(l).calls, 1);
    EXPECT_EQ(counts(l).additions, 2);        // x + y, and 2 + t0 (Horner form)
    EXPECT_EQ(counts(l).multiplications, 1);  // (2 + t0)*t0
    const ex back = lower::lift(l.pool, l.root, {{"t0", shared}, {"x[0]", x}, {"x[1]", y}});
    EXPECT_TRUE((back - (shared * shared + 2 * shared)).expand().is_zero()) << back;
}

namespace {

// The keys of the graph's nodes below `id` (itself included).
std::set<std::string> keys_below(const ExpressionGraph& graph, int id) {
    std::set<std::string> keys;
    std::vector<int> open{id};
    while (!open.empty()) {
        const ExpressionGraph::Node& n = graph.node(open.back());
        open.pop_back();
        if (keys.insert(n.key).second) open.insert(open.end(), n.args.begin(), n.args.end());
    }
    return keys;
}

}  // namespace

// k x - k y is k (x - y): one product, not two (the expanded form of a
// tracking error); the difference has one sign for k x - k y and k y - k x,
// so that both read one x - y.
TEST(Lowering, TermsOfOneCoefficientShareItsProduct) {
    const ex error = k * x - k * y + a * sin(x);
    const Lowered l = lowered(error);
    EXPECT_EQ(counts(l).multiplications, 2);  // k (x - y), a sin x
    EXPECT_EQ(counts(l).additions, 2);
    const ex back = lower::lift(l.pool, l.root, {{"x[0]", x}, {"x[1]", y}, {"p.k", k}, {"p.a", a}});
    EXPECT_TRUE((back - error).expand().is_zero()) << back;
    ExpressionGraph graph = test_graph();
    const std::set<std::string> one = keys_below(graph, graph.add(k * x - k * y + sin(x)));
    const std::set<std::string> other = keys_below(graph, graph.add(k * y - k * x + cos(y)));
    EXPECT_TRUE(one.count(to_term(x - y).key) || one.count(to_term(y - x).key));
    std::vector<std::string> both;
    std::set_intersection(one.begin(), one.end(), other.begin(), other.end(), std::back_inserter(both));
    EXPECT_TRUE(std::find(both.begin(), both.end(), to_term(x - y).key) != both.end() ||
                std::find(both.begin(), both.end(), to_term(y - x).key) != both.end());
}

// A number beside a sum whose terms are products with sums of terms with
// constants of their own goes into those sums: 1/2 sin y ((a x + b y) sin x
// + (k x + b y) cos y) is sin y ((a/2 x + b/2 y) sin x + (k/2 x + b/2 y) cos y),
// the halves joining the coefficients (computed ahead: no product of its
// own). Not where it would leave a division by a parameter: 1/2 of 2/a y is
// not y/a (2/a is a coefficient; y/a divides).
TEST(Lowering, ANumberGoesIntoNestedSumsButMakesNoDivision) {
    ExpressionGraph graph = test_graph();
    const ex e = numeric(1, 2) * sin(y) * ((a * x + b * y) * sin(x) + (k * x + b * y) * cos(y));
    const std::set<std::string> into = keys_below(graph, graph.add(e));
    for (const ex& half : {a / 2, b / 2, k / 2}) EXPECT_TRUE(into.count(to_term(half).key)) << half;
    const Lowered l = lowered(e);
    std::map<std::string, ex> values{{"x[0]", x}, {"x[1]", y}, {"p.a", a}, {"p.b", b}, {"p.k", k}};
    for (const lower::Statement& s : l.statements)
        if (s.kind == lower::Statement::Kind::declare) values[s.name] = lower::lift(l.pool, *s.value, values);
    const ex back = lower::lift(l.pool, l.root, values);
    EXPECT_TRUE((back - e).expand().is_zero()) << back;
    const ex reciprocal = numeric(1, 2) * sin(y) * ((2 * y / a + 3 * x) * sin(x) + (6 * x + 8 * y) * cos(y));
    const std::set<std::string> keys = keys_below(graph, graph.add(reciprocal));
    EXPECT_FALSE(keys.count(to_term(y / a).key)) << "y/a: a division where 2/a was a coefficient";
    EXPECT_TRUE(keys.count(to_term(2 / a).key)) << fmt::format("{}", fmt::join(keys, "\n"));
}

TEST(Lowering, ReciprocalsOfOneBaseShareOneDivision) {
    // 1/d, 1/d^2 and 1/d^3 of one varying base d = x + y: one division, the powers by products.
    const ex d = x + y;
    const ex e = a / d + b / pow(d, 2) + k / pow(d, 3);
    const Lowered l = lowered(e);
    EXPECT_EQ(counts(l).divisions, 1);
    std::map<std::string, ex> at{{"x[0]", x}, {"x[1]", y}, {"p.a", a}, {"p.b", b}, {"p.k", k}};
    for (const lower::LiftedPath& path : lower::lift_paths(l.pool, l.statements, at)) at = path.values;
    const ex back = lower::lift(l.pool, l.root, at);
    const lst point{x == numeric(3, 7), y == numeric(5, 11), a == 2, b == numeric(-1, 3), k == 5};
    EXPECT_TRUE((back.subs(point) - e.subs(point)).is_zero()) << back;
}

// The band bodies of a switched law read what the mode selection computed
// (lower/shared_values.cpp): flat_placed's band input u1 = N side(x3) Q, where
// the handover test computes Q side(x3). With the decision on, the band
// branch multiplies once; without, it computes the quadratic form again.
namespace {

const lower::Function& control_with_k(const lower::Module& module) {
    for (const lower::Function& f : module.functions)
        if (f.name == "control" && f.variant == "coefficients" && !f.forwarding) return f;
    throw std::logic_error("no control(k, ...)");
}

// The branch of `body` that sets out.mode to `mode`.
const lower::Block* branch_of(const lower::ExprPool& pool, const lower::Block& body, const std::string& mode) {
    for (const lower::Statement& s : body) {
        if (s.kind != lower::Statement::Kind::if_) continue;
        for (const lower::Statement& t : s.then_block)
            if (t.kind == lower::Statement::Kind::assign && lower::place_key(t.place) == "out.mode" && pool[*t.value].name == mode)
                return &s.then_block;
    }
    return nullptr;
}

lower::OperationCounts input_operations(const lower::ExprPool& pool, const lower::Block& branch, const std::string& input) {
    for (const lower::Statement& s : branch)
        if (s.kind == lower::Statement::Kind::assign && lower::place_key(s.place) == input) return lower::count_operations(pool, *s.value);
    throw std::logic_error("no " + input);
}

}  // namespace

TEST(Lowering, BandBodiesReadWhatTheSelectionComputed) {
    const Compiled compiled = compile_spec(std::string(CTRLGEN_SOURCE_DIR) + "/specs/amb_selfsensing4.toml");
    const Law* law = nullptr;
    for (const Law& l : compiled.laws)
        if (l.name == "flat_placed") law = &l;
    ASSERT_NE(law, nullptr);
    lower::LoweringOptions off;
    off.shared_selection = false;
    const lower::Module shared = lower::lower_law(compiled.model, *law), apart = lower::lower_law(compiled.model, *law, off);
    const lower::Function &with = control_with_k(shared), &without = control_with_k(apart);
    for (const char* mode : {"a1_band", "a2_band"}) {
        const lower::Block* a = branch_of(shared.expressions, with.body, mode);
        const lower::Block* b = branch_of(apart.expressions, without.body, mode);
        ASSERT_TRUE(a && b) << mode;
        const std::string input = std::string(mode) == "a1_band" ? "out.u[1]" : "out.u[0]";
        const lower::OperationCounts read = input_operations(shared.expressions, *a, input);
        const lower::OperationCounts computed = input_operations(apart.expressions, *b, input);
        EXPECT_EQ(read.multiplications, 1) << mode;  // N times the selection's value
        EXPECT_EQ(read.additions, 0) << mode;
        EXPECT_EQ(read.calls, 0) << mode;  // side() is in the shared value
        EXPECT_GE(computed.multiplications, 7) << mode;
        EXPECT_GE(computed.additions, 4) << mode;
        EXPECT_EQ(computed.calls, 1) << mode;
    }
    // The regular modes read the band value's numerator (after a handover inside a band the
    // selection has it): a factor times it over the divisor, where they computed the sum apart.
    for (const char* mode : {"a1", "a2"}) {  // a2, the last, is the body's own end
        const bool last = std::string(mode) == "a2";
        const lower::Block* a = last ? &with.body : branch_of(shared.expressions, with.body, mode);
        const lower::Block* b = last ? &without.body : branch_of(apart.expressions, without.body, mode);
        ASSERT_TRUE(a && b) << mode;
        const std::string input = std::string(mode) == "a1" ? "out.u[1]" : "out.u[0]";
        const lower::OperationCounts read = input_operations(shared.expressions, *a, input);
        const lower::OperationCounts computed = input_operations(apart.expressions, *b, input);
        EXPECT_LE(read.multiplications, 1) << mode;  // the factor times the shared numerator
        EXPECT_EQ(read.divisions, 1) << mode;
        EXPECT_EQ(read.additions, 0) << mode;
        EXPECT_GE(computed.multiplications, 5) << mode;
        EXPECT_GE(computed.additions, 4) << mode;
    }
    // Computed once ahead of the selection, under the memory and band tests: four values, per
    // alternative its band value and the numerator it is made of.
    int ahead = 0;
    for (const lower::Statement& s : with.body)
        if (s.kind == lower::Statement::Kind::declare && s.mutable_local && s.type.kind == lower::Type::Kind::scalar) ++ahead;
    EXPECT_EQ(ahead, 4);
    for (const lower::Statement& s : without.body)
        EXPECT_FALSE(s.kind == lower::Statement::Kind::declare && s.mutable_local && s.type.kind == lower::Type::Kind::scalar);
}
