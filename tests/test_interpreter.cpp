// The interpreter of the lowered program (generator/lower/interpreter.hpp) on
// small hand-built modules: values against hand-computed ones, the concrete
// syntax's order of operations (a float run differs from the double run
// exactly where float rounds), statements, modes and memory, calls of the
// module's own functions, refusals of unbound reads and ill-formed programs,
// and every kernel of evaluate_call() bit for bit against the runtime's.
#include "lower/interpreter.hpp"

#include "ctrlgen/runtime.hpp"
#include "symbolic/functions.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

using namespace ctrlgen::lower;

namespace {

// Builds expressions of a module in the concrete syntax.
struct Builder {
    Module m;
    ExprPool& pool() { return m.expressions; }
    ExprId number(double v) { return pool().number(GiNaC::numeric(v)); }
    ExprId rational(int a, int b) { return pool().number(GiNaC::numeric(a, b)); }
    ExprId at(std::string root, std::string field = {}, std::vector<int> index = {}) {
        return pool().read(Place{std::move(root), std::move(field), std::move(index)});
    }
    ExprId sum(std::vector<ExprId> args, std::vector<bool> negated = {}) {
        Expr e;
        e.kind = Expr::Kind::sum;
        e.args = std::move(args);
        e.negated = std::move(negated);
        return pool().add(std::move(e));
    }
    ExprId product(std::vector<ExprId> args, std::vector<ExprId> denominator = {}, bool negative = false, bool grouped = true) {
        Expr e;
        e.kind = Expr::Kind::product;
        e.args = std::move(args);
        e.denominator = std::move(denominator);
        e.negative = negative;
        e.grouped = grouped;
        return pool().add(std::move(e));
    }
    Function& function(std::string name, Type result, std::vector<Argument> arguments) {
        Function f;
        f.name = std::move(name);
        f.result = std::move(result);
        f.arguments = std::move(arguments);
        m.functions.push_back(std::move(f));
        return m.functions.back();
    }
};

template <typename Scalar>
Value<Scalar> params(double mass, double k) {
    return Value<Scalar>::record_of("Params")
        .set("m", Value<Scalar>::scalar(static_cast<Scalar>(mass)))
        .set("k", Value<Scalar>::scalar(static_cast<Scalar>(k)));
}

template <typename Scalar>
Value<Scalar> vec(std::vector<double> v) {
    std::vector<Scalar> s;
    for (double x : v) s.push_back(static_cast<Scalar>(x));
    return Value<Scalar>::vector(s);
}

// f(p, x) = -x0*p.k/(p.m*x1) + 0.5*x2 - 3, x of kStates = 3 entries
Builder arithmetic_module() {
    Builder b;
    b.m.constants.push_back({"", "kStates", Type::integer(), "3", ""});
    const ExprId ratio = b.product({b.at("x", "", {0}), b.at("p", "k")}, {b.at("p", "m"), b.at("x", "", {1})}, true);
    const ExprId body = b.sum({ratio, b.product({b.rational(1, 2), b.at("x", "", {2})}), b.number(3)}, {false, false, true});
    Function& f = b.function("f", Type::scalar(), {{"p", Type::record("Params")}, {"x", Type::vector(3, "kStates")}});
    f.body = {Statement::ret(body)};
    return b;
}

}  // namespace

TEST(Interpreter, ComputesTheExpressionAsWritten) {
    const Builder b = arithmetic_module();
    const Interpreter<double> run(b.m);
    // -(1*3)/(2*4) + 0.5*6 - 3 = -0.375 + 3 - 3
    EXPECT_EQ(run.run("f", {{"p", params<double>(2, 3)}, {"x", vec<double>({1, 4, 6})}}).result.as_scalar(), -0.375);
    // -(2*5)/(4*(-1)) + 0.5*1 - 3 = 2.5 + 0.5 - 3 = 0
    EXPECT_EQ(run.run("f", {{"p", params<double>(4, 5)}, {"x", vec<double>({2, -1, 1})}}).result.as_scalar(), 0.0);
    const Interpreter<float> in_float(b.m);
    EXPECT_EQ(in_float.run("f", {{"p", params<float>(2, 3)}, {"x", vec<float>({1, 4, 6})}}).result.as_scalar(), -0.375f);
}

// ((x + 1) - x) and ((x - x) + 1) are 1 in double at x = 1e8; in float the
// first loses the 1 (1e8 + 1 rounds to 1e8), as the float code does. And a
// literal is the double the printer spells, rounded to float as Scalar(0.1).
TEST(Interpreter, FloatRoundsEveryOperationInTheProgramsOrder) {
    Builder b;
    const ExprId x = b.at("x");
    const ExprId one_in_the_middle = b.sum({x, b.number(1), x}, {false, false, true});
    const ExprId one_at_the_end = b.sum({x, x, b.number(1)}, {false, true, false});
    const ExprId tenth = b.product({b.number(0.1), x});
    const ExprId root = b.pool().call("sqrt", {x});
    for (auto [name, e] : std::vector<std::pair<std::string, ExprId>>{
             {"middle", one_in_the_middle}, {"end", one_at_the_end}, {"tenth", tenth}, {"root", root}}) {
        Function& f = b.function(name, Type::scalar(), {{"x", Type::scalar()}});
        f.body = {Statement::ret(e)};
    }
    const Interpreter<double> d(b.m);
    const Interpreter<float> f(b.m);
    const auto at = [](auto& interpreter, const std::string& name, auto x) {
        using S = decltype(x);
        return interpreter.run(name, {{"x", Value<S>::scalar(x)}}).result.as_scalar();
    };
    EXPECT_EQ(at(d, "middle", 1e8), 1.0);
    EXPECT_EQ(at(f, "middle", 1e8f), 0.0f);
    EXPECT_EQ(at(d, "end", 1e8), 1.0);
    EXPECT_EQ(at(f, "end", 1e8f), 1.0f);
    // 0.1 * 3: in double 0.30000000000000004, in float float(0.1) * 3 rounded.
    EXPECT_EQ(at(d, "tenth", 3.0), 0.1 * 3.0);
    EXPECT_EQ(at(f, "tenth", 3.0f), static_cast<float>(0.1) * 3.0f);
    EXPECT_NE(static_cast<double>(at(f, "tenth", 3.0f)), at(d, "tenth", 3.0));
    EXPECT_EQ(at(f, "root", 2.0f), std::sqrt(2.0f));
    EXPECT_NE(static_cast<double>(at(f, "root", 2.0f)), at(d, "root", 2.0));
}

// -a*b/(c*d): the minus on a, one division by c*d. At a = 1, b = 1e-30,
// c = d = 1e-30 in float the denominator underflows to 0 (1e-60) and the
// result is -inf; a division by c, then by d, would give -1e30.
TEST(Interpreter, OneDivisionByTheDenominatorsProduct) {
    Builder b;
    const ExprId e = b.product({b.at("a"), b.at("b")}, {b.at("c"), b.at("d")}, true);
    Function& f = b.function("f", Type::scalar(), {{"a", Type::scalar()}, {"b", Type::scalar()}, {"c", Type::scalar()}, {"d", Type::scalar()}});
    f.body = {Statement::ret(e)};
    const Interpreter<float> in_float(b.m);
    const auto s = [](float v) { return Value<float>::scalar(v); };
    const float r = in_float.run("f", {{"a", s(1)}, {"b", s(1e-30f)}, {"c", s(1e-30f)}, {"d", s(1e-30f)}}).result.as_scalar();
    EXPECT_TRUE(std::isinf(r) && r < 0) << r;
    const Interpreter<double> in_double(b.m);
    const auto t = [](double v) { return Value<double>::scalar(v); };
    EXPECT_DOUBLE_EQ(in_double.run("f", {{"a", t(3)}, {"b", t(4)}, {"c", t(2)}, {"d", t(-8)}}).result.as_scalar(), 0.75);
    // The same product without its parentheses would print a/c*d: refused.
    b.m.expressions = ExprPool();
    const ExprId ungrouped = b.product({b.at("a")}, {b.at("c"), b.at("d")}, false, false);
    b.m.functions.back().body = {Statement::ret(ungrouped)};
    const Interpreter<double> refused(b.m);
    EXPECT_THROW(refused.run("f", {{"a", t(1)}, {"b", t(1)}, {"c", t(2)}, {"d", t(3)}}), InterpreterError);
}

namespace {

Statement own_call(const std::string& name, std::vector<ExprId> args) {
    Statement s = Statement::call(name, std::move(args));
    s.own = true;
    return s;
}

// A law with modes, a remembered mode, a limit, a fault test and a step:
//   evaluate(c, y, memory&) -> Output out
//     e = c.k * y[0]; out.e = e
//     if (e > 1 || memory.mode == big) { out.mode = big; out.u[0] = e;
//                                         if (limit(out.u[0], -c.high, c.high)) out.mode = big_saturated }
//     else { out.mode = small; out.u[0] = -e }
//     out.previous = mode_index(memory.mode)
//     memory.mode = out.mode
//     if (!all_finite(out.u, y[0])) { fault(out); return out }   (the program's own fault(): u zero, mode fault)
//     return out
//   twice(c, y, memory&) -> Output: evaluate(c, y, memory) then evaluate again
Builder law_module() {
    Builder b;
    b.m.enumerations.push_back({"Mode", "", {"small", "big", "big_saturated", "fault"}, {}, {}});
    b.m.records.push_back({"Gains", {{"k", Type::scalar(), b.number(2), "gain"}, {"high", Type::scalar(), b.number(1), "limit"}}, {}, true});
    b.m.records.push_back({"Output", {{"u", Type::vector(1), {}, ""}, {"mode", Type::mode(), {}, ""}, {"e", Type::scalar(), {}, ""},
                                      {"previous", Type::scalar(), {}, ""}}, {}, true});
    b.m.records.push_back({"Memory", {{"mode", Type::mode(), b.pool().mode_value("small"), ""}}, {}, false});
    const Type output = Type::record("Output");

    const std::vector<Argument> arguments = {{"c", Type::record("Gains")}, {"y", Type::vector(1)}, {"memory", Type::record("Memory"), true}};
    Function& evaluate = b.function("evaluate", output, arguments);
    evaluate.result_name = "out";
    const ExprId e = b.at("e");
    const ExprId big = b.pool().logical("||", {b.pool().relation(">", e, b.number(1)),
                                               b.pool().relation("==", b.at("memory", "mode"), b.pool().mode_value("big"))});
    const ExprId limited = b.pool().call("limit", {b.at("out", "u", {0}), b.product({b.at("c", "high")}, {}, true), b.at("c", "high")});
    Statement choose = Statement::if_then(big, {Statement::assign({"out", "mode", {}}, b.pool().mode_value("big")),
                                                Statement::assign({"out", "u", {0}}, e),
                                                Statement::if_then(limited, {Statement::assign({"out", "mode", {}}, b.pool().mode_value("big_saturated"))})});
    choose.else_block = {Statement::assign({"out", "mode", {}}, b.pool().mode_value("small")),
                         Statement::assign({"out", "u", {0}}, b.product({e}, {}, true))};
    Expr previous;
    previous.kind = Expr::Kind::mode_index;
    previous.place = {"memory", "mode", {}};
    const ExprId finite = b.pool().call("all_finite", {b.at("out", "u"), b.at("y", "", {0})});
    evaluate.body = {
        Statement::declare(Type::scalar(), "e", b.product({b.at("c", "k"), b.at("y", "", {0})})),
        Statement::assign({"out", "e", {}}, e),
        choose,
        Statement::assign({"out", "previous", {}}, b.pool().add(previous)),
        Statement::assign({"memory", "mode", {}}, b.at("out", "mode")),
        Statement::if_then(b.pool().negation(finite), {own_call("fault", {b.at("out")}), Statement::ret_named("out")}),
        Statement::ret_named("out"),
    };
    Function& twice = b.function("twice", output, arguments);
    const ExprId once = b.pool().invoke("evaluate", {b.at("c"), b.at("y"), b.at("memory")});
    twice.body = {Statement::declare(output, "first", once), Statement::comment("again, from the mode the first left"),
                  Statement::ret(b.pool().invoke("evaluate", {b.at("c"), b.at("y"), b.at("memory")}))};
    return b;
}

struct LawRun {
    double u, e, previous;
    std::string mode, remembered;
};

LawRun run_law(const Interpreter<double>& law, const std::string& function, double y, const std::string& previous_mode) {
    Value<double> memory = law.defaults("Memory");
    memory.set("mode", Value<double>::mode(law.mode_index(previous_mode)));
    const auto run = law.run(function, {{"c", law.defaults("Gains")}, {"y", Value<double>::vector({y})}, {"memory", memory}});
    const Value<double>& out = run.result;
    return {out.at("u").numbers[0], out.at("e").as_scalar(), out.at("previous").as_scalar(), law.mode_name(out.at("mode").whole),
            law.mode_name(run.outputs.at("memory").at("mode").whole)};
}

}  // namespace

TEST(Interpreter, RunsStatementsModesAndMemory) {
    const Builder b = law_module();
    const Interpreter<double> law(b.m);
    EXPECT_EQ(law.defaults("Gains").at("k").as_scalar(), 2.0);
    EXPECT_EQ(law.mode_name(law.defaults("Memory").at("mode").whole), "small");

    LawRun r = run_law(law, "evaluate", 0.2, "small");  // e = 0.4: small, u = -0.4
    EXPECT_EQ(r.mode, "small");
    EXPECT_DOUBLE_EQ(r.u, -0.4);
    EXPECT_DOUBLE_EQ(r.e, 0.4);
    EXPECT_EQ(r.previous, 0.0);
    EXPECT_EQ(r.remembered, "small");

    r = run_law(law, "evaluate", 2, "small");  // e = 4 > 1: big, limited to 1
    EXPECT_EQ(r.mode, "big_saturated");
    EXPECT_EQ(r.u, 1.0);
    EXPECT_EQ(r.remembered, "big_saturated");

    r = run_law(law, "evaluate", 0.2, "big");  // remembered big: u = e = 0.4, within the limit
    EXPECT_EQ(r.mode, "big");
    EXPECT_DOUBLE_EQ(r.u, 0.4);
    EXPECT_EQ(r.previous, 1.0);

    r = run_law(law, "evaluate", -3, "big");  // -6 below -1: limited to -1
    EXPECT_EQ(r.mode, "big_saturated");
    EXPECT_EQ(r.u, -1.0);

    r = run_law(law, "evaluate", std::nan(""), "small");  // NaN: the fault, u = 0, memory keeps the mode chosen
    EXPECT_EQ(r.mode, "fault");
    EXPECT_EQ(r.u, 0.0);
    EXPECT_EQ(r.remembered, "small");

    // twice(): the first call leaves memory big_saturated, which the second
    // reads as its previous mode (the Memory written back through the nested call).
    r = run_law(law, "twice", 2, "small");
    EXPECT_EQ(r.mode, "big_saturated");
    EXPECT_EQ(r.previous, 2.0);
}

// One expression of the pool, as outside_float needs a parameter-only part:
// -x0*p.k/(p.m*x1) at p.k = 3, p.m = 2, x = (1, 4, 6) is -3/8.
TEST(Interpreter, EvaluatesOneExpressionWithItsPlacesBound) {
    Builder b = arithmetic_module();
    const ExprId whole = b.m.functions[0].body[0].value.value();
    const ExprId first = b.m.expressions[whole].args[0];
    const Interpreter<double> run(b.m);
    EXPECT_EQ(run.evaluate(first, {{"p", params<double>(2, 3)}, {"x", vec<double>({1, 4, 6})}}).as_scalar(), -0.375);
    EXPECT_THROW(run.evaluate(first, {{"p", params<double>(2, 3)}}), InterpreterError);  // x unbound
}

TEST(Interpreter, RefusesReadsOfUnboundPlaces) {
    const Builder b = arithmetic_module();
    const Interpreter<double> run(b.m);
    const auto message = [&](Interpreter<double>::Bindings bindings) {
        try {
            run.run("f", std::move(bindings));
        } catch (const InterpreterError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const Value<double> partial = Value<double>::record_of("Params").set("k", Value<double>::scalar(1));
    EXPECT_EQ(message({{"x", vec<double>({1, 2, 3})}}), "interpreter: f: reads p.k, which is not bound");
    EXPECT_EQ(message({{"p", partial}, {"x", vec<double>({1, 2, 3})}}), "interpreter: f: reads p.m, which is not bound");
    EXPECT_EQ(message({{"p", params<double>(1, 1)}, {"x", vec<double>({1, 2})}}),
              "interpreter: f: the argument `x` is a vector of 2, not of its type");
    EXPECT_EQ(message({{"p", params<double>(1, 1)}, {"x", vec<double>({1, 2, 3})}, {"z", vec<double>({1})}}),
              "interpreter: f: no argument `z`");
}

TEST(Interpreter, RefusesIllFormedPrograms) {
    Builder b;
    const ExprId past_the_end = b.at("x", "", {1});
    b.function("past_the_end", Type::scalar(), {{"x", Type::vector(1)}}).body = {Statement::ret(past_the_end)};
    b.function("writes_an_input", Type::none(), {{"x", Type::vector(1)}}).body = {Statement::assign({"x", "", {0}}, b.number(1))};
    b.function("no_return", Type::scalar(), {{"x", Type::vector(1)}}).body = {Statement::comment("nothing")};
    b.function("kind", Type::scalar(), {{"x", Type::vector(1)}}).body = {Statement::ret(b.pool().relation("<", b.number(1), b.number(2)))};
    b.function("local", Type::scalar(), {{"x", Type::vector(1)}}).body = {Statement::ret(b.at("t0"))};
    b.function("unknown", Type::scalar(), {{"x", Type::vector(1)}}).body = {Statement::ret(b.pool().call("cbrt", {b.number(8)}))};
    const Interpreter<double> run(b.m);
    const auto message = [&](const std::string& name) {
        try {
            run.run(name, {{"x", Value<double>::vector({1})}});
        } catch (const InterpreterError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_EQ(message("past_the_end"), "interpreter: past_the_end: reads x[1], past the end of a vector of 1");
    EXPECT_EQ(message("writes_an_input"), "interpreter: writes_an_input: writes x[0], which is read only");
    EXPECT_EQ(message("no_return"), "interpreter: no_return: ends without returning its result");
    EXPECT_EQ(message("kind"), "interpreter: kind: the result is a boolean, not of its type");
    EXPECT_EQ(message("local"), "interpreter: local: reads t0, which is not bound");
    EXPECT_EQ(message("unknown"), "interpreter: unknown: no function or kernel `cbrt`");
    EXPECT_THROW(run.function("past_the_end", "coefficients"), InterpreterError);
}

TEST(Interpreter, ReadsConstantsAndPi) {
    Builder b;
    b.m.constants.push_back({"", "kStates", Type::integer(), "3", ""});
    b.m.constants.push_back({"", "kHalf", Type::scalar(), "0.5", ""});
    Expr pi;
    pi.kind = Expr::Kind::constant;
    pi.name = "pi";
    const ExprId e = b.product({b.pool().add(pi), b.at("kHalf")});
    b.function("f", Type::scalar(), {}).body = {Statement::ret(e)};
    b.function("n", Type::integer(), {}).body = {Statement::ret(b.at("kStates"))};
    const Interpreter<double> run(b.m);
    EXPECT_EQ(run.run("f", {}).result.as_scalar(), 3.141592653589793 * 0.5);
    EXPECT_EQ(run.run("n", {}).result.whole, 3);
    const Interpreter<float> in_float(b.m);
    EXPECT_EQ(in_float.run("f", {}).result.as_scalar(), static_cast<float>(3.141592653589793) * 0.5f);
}

namespace {

template <typename Scalar>
Scalar call1(const std::string& name, std::vector<Scalar> values) {
    std::vector<Value<Scalar>> args;
    for (Scalar v : values) args.push_back(Value<Scalar>::scalar(v));
    return evaluate_call<Scalar>(name, args).as_scalar();
}

template <typename Scalar>
bool same(Scalar a, Scalar b) {
    return (std::isnan(a) && std::isnan(b)) || std::memcmp(&a, &b, sizeof a) == 0;
}

// Every kernel at random arguments, NaN, infinities and signed zeros among
// them, bit for bit against runtime/ctrlgen/runtime.hpp.
template <typename Scalar>
void kernels_against_runtime() {
    std::mt19937 rng(3);
    const std::vector<Scalar> special = {Scalar(0), Scalar(-0.0), Scalar(1), Scalar(-1), std::numeric_limits<Scalar>::quiet_NaN(),
                                         std::numeric_limits<Scalar>::infinity(), -std::numeric_limits<Scalar>::infinity()};
    std::uniform_real_distribution<double> unit(-2, 2);
    const auto draw = [&]() -> Scalar {
        return rng() % 4 == 0 ? special[rng() % special.size()] : static_cast<Scalar>(unit(rng));
    };
    for (int k = 0; k < 2000; ++k) {
        const Scalar a = draw(), b = draw(), lo = std::min(draw(), Scalar(0)), hi = std::max(draw(), Scalar(0));
        EXPECT_TRUE(same(call1<Scalar>("sign", {a}), ctrlgen::sign(a)));
        EXPECT_TRUE(same(call1<Scalar>("side", {a}), ctrlgen::side(a)));
        EXPECT_TRUE(same(call1<Scalar>("project", {a, b, lo, hi}), ctrlgen::project(a, b, lo, hi)));
        EXPECT_TRUE(same(call1<Scalar>("project_step", {a, b, lo, hi}), ctrlgen::project_step(a, b, lo, hi)));
        EXPECT_TRUE(same(call1<Scalar>("saturate", {a, lo, hi}), ctrlgen::saturate(a, lo, hi)));
        EXPECT_TRUE(same(call1<Scalar>("atan2", {a, b}), std::atan2(a, b)));
        EXPECT_TRUE(same(call1<Scalar>("pow", {std::abs(a), b}), std::pow(std::abs(a), b)));
        std::vector<Value<Scalar>> args = {Value<Scalar>::scalar(a), Value<Scalar>::scalar(lo), Value<Scalar>::scalar(hi)};
        Scalar u = a;
        if (std::isnan(a)) continue;  // limit() is called on finite u only
        EXPECT_EQ(evaluate_call<Scalar>("limit", args).as_boolean(), ctrlgen::limit(u, lo, hi));
        EXPECT_TRUE(same(args[0].as_scalar(), u));
        ctrlgen::Vector<Scalar, 5> v{};
        std::vector<Scalar> entries;
        for (int i = 0; i < 5; ++i) entries.push_back(v[i] = rng() % 8 == 0 ? draw() : static_cast<Scalar>(unit(rng)));
        std::vector<Value<Scalar>> finite = {Value<Scalar>::vector(entries), Value<Scalar>::scalar(b)};
        EXPECT_EQ(evaluate_call<Scalar>("all_finite", finite).as_boolean(), ctrlgen::all_finite(v, b));
    }
}

template <typename Scalar>
void hold_against_runtime() {
    ctrlgen::Matrix<Scalar, 2, 2> A{{Scalar(0), Scalar(256), Scalar(-234.375), Scalar(-400)}}, Ad{};
    ctrlgen::Matrix<Scalar, 2, 1> B{{Scalar(0), Scalar(2048)}}, Bd{};
    const Scalar h = Scalar(0.001);
    ctrlgen::zero_order_hold(A, B, h, Ad, Bd);
    std::vector<Value<Scalar>> args = {Value<Scalar>::matrix(2, 2, {A.data, A.data + 4}), Value<Scalar>::matrix(2, 1, {B.data, B.data + 2}),
                                       Value<Scalar>::scalar(h), Value<Scalar>::matrix(2, 2, std::vector<Scalar>(4)),
                                       Value<Scalar>::matrix(2, 1, std::vector<Scalar>(2))};
    EXPECT_EQ(evaluate_call<Scalar>("zero_order_hold", args).kind, Type::Kind::none);
    EXPECT_EQ(written_arguments("zero_order_hold"), (std::vector<size_t>{3, 4}));
    for (int i = 0; i < 4; ++i) EXPECT_TRUE(same(args[3].numbers[static_cast<size_t>(i)], Ad.data[i])) << i;
    for (int i = 0; i < 2; ++i) EXPECT_TRUE(same(args[4].numbers[static_cast<size_t>(i)], Bd.data[i])) << i;
    EXPECT_NE(Ad(0, 1), Scalar(0));  // the hold did something
    const ctrlgen::Vector<Scalar, 2> z{{Scalar(0.3), Scalar(-1.5)}};
    const ctrlgen::Vector<Scalar, 1> w{{Scalar(0.7)}};
    const auto next = ctrlgen::hold_step(Ad, Bd, z, w);
    std::vector<Value<Scalar>> step = {args[3], args[4], Value<Scalar>::vector({z.data, z.data + 2}), Value<Scalar>::vector({w.data, w.data + 1})};
    const Value<Scalar> got = evaluate_call<Scalar>("hold_step", step);
    for (int i = 0; i < 2; ++i) EXPECT_TRUE(same(got.numbers[static_cast<size_t>(i)], next[i])) << i;
}

}  // namespace

namespace {

// rates(at) = (at1, -at0 - 0.5*at1) and step(z, dt) = KERNEL(rates(at), z, dt)
// against the runtime's heun_step and rk4_step of the same rate.
template <typename Scalar>
void integrators_against_runtime() {
    Builder b;
    const ExprId second = b.sum({b.product({b.at("at", "", {0})}, {}, true), b.product({b.number(0.5), b.at("at", "", {1})})}, {false, true});
    Function& rates = b.function("rates", Type::vector(2), {{"at", Type::vector(2)}});
    rates.result_name = "out";
    rates.body = {Statement::assign({"out", "", {0}}, b.at("at", "", {1})), Statement::assign({"out", "", {1}}, second),
                  Statement::ret_named("out")};
    const ExprId rate = b.pool().invoke("rates", {b.at("at")});
    for (const char* kernel : {"heun_step", "rk4_step"})
        b.function(kernel, Type::vector(2), {{"z", Type::vector(2)}, {"dt", Type::scalar()}}).body = {
            Statement::ret(b.pool().call(kernel, {rate, b.at("z"), b.at("dt")}))};
    const Interpreter<Scalar> program(b.m);
    const auto f = [](Scalar, const ctrlgen::Vector<Scalar, 2>& x) {
        return ctrlgen::Vector<Scalar, 2>{{x[1], -x[0] - Scalar(0.5) * x[1]}};
    };
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> unit(-1, 1);
    for (int k = 0; k < 100; ++k) {
        const ctrlgen::Vector<Scalar, 2> z{{static_cast<Scalar>(unit(rng)), static_cast<Scalar>(unit(rng))}};
        const Scalar dt = static_cast<Scalar>(0.1 * (1 + unit(rng)));
        const typename Interpreter<Scalar>::Bindings at{{"z", Value<Scalar>::vector({z[0], z[1]})}, {"dt", Value<Scalar>::scalar(dt)}};
        const auto heun = ctrlgen::heun_step(f, Scalar(0), z, dt), rk4 = ctrlgen::rk4_step(f, Scalar(0), z, dt);
        const Value<Scalar> h = program.run("heun_step", at).result, r = program.run("rk4_step", at).result;
        for (int i = 0; i < 2; ++i) {
            EXPECT_TRUE(same(h.numbers[static_cast<size_t>(i)], heun[i])) << k << " heun " << i;
            EXPECT_TRUE(same(r.numbers[static_cast<size_t>(i)], rk4[i])) << k << " rk4 " << i;
        }
        EXPECT_NE(h.numbers[0], r.numbers[0] + Scalar(1));  // both computed (not a stub)
    }
}

}  // namespace

TEST(Interpreter, IntegratorsStepAsTheRuntimeDoes) {
    integrators_against_runtime<double>();
    integrators_against_runtime<float>();
}

TEST(Interpreter, KernelsComputeWhatTheRuntimeComputes) {
    kernels_against_runtime<double>();
    kernels_against_runtime<float>();
    hold_against_runtime<double>();
    hold_against_runtime<float>();
}

// Every function of the table (symbolic/functions.hpp) is computed here, and
// in double at finite arguments to the bits of the table's own value (which
// NumericForm and evaluate(law) compute with); only at NaN do sign and side
// differ, where the code gives 0 and 1 and the table NaN.
TEST(Interpreter, ComputesEveryFunctionOfTheTable) {
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> unit(0.05, 0.95);
    for (const ctrlgen::FunctionEntry& f : ctrlgen::function_table()) {
        for (int k = 0; k < 50; ++k) {
            std::vector<double> a;
            for (unsigned i = 0; i < f.arity; ++i) a.push_back(k % 2 ? unit(rng) : -unit(rng));
            if (std::string(f.name) == "project" || std::string(f.name) == "project_step") a[2] = -1, a[3] = 1;
            EXPECT_TRUE(same(call1<double>(f.name, a), f.value(a.data()))) << f.name << " at " << a[0];
            std::vector<float> b(a.begin(), a.end());
            EXPECT_NO_THROW(call1<float>(f.name, b)) << f.name;
        }
    }
    const double nan = std::nan("");
    EXPECT_EQ(call1<double>("sign", {nan}), 0.0);
    EXPECT_EQ(call1<double>("side", {nan}), 1.0);
}
