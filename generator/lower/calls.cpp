// evaluate_call(): the functions of the function table
// (symbolic/functions.hpp: sin, sqrt, abs, sign, pow, project, ...) and the
// runtime's other kernels (runtime/ctrlgen/runtime.hpp: limit, all_finite,
// saturate, zero_order_hold, hold_step, heun_step, rk4_step) in the
// interpreter's Scalar, each written as the runtime writes it, operation for
// operation, so that a float run rounds where the float code rounds. The
// table says which functions exist and their arities; their values here are
// the code's (sign(NaN) = 0 as the runtime has it). sin and cos are the
// runtime's own ctrlgen::sin and ctrlgen::cos, called here, not rewritten:
// their reduction and polynomials are the code's bit for bit, in float too.
#include "lower/interpreter.hpp"

#include "symbolic/functions.hpp"

#include "ctrlgen/runtime.hpp"

#include <cmath>
#include <map>

namespace ctrlgen::lower {

namespace {

template <typename Scalar>
using V = Value<Scalar>;

template <typename Scalar>
void need(const std::string& name, const std::vector<V<Scalar>>& args, size_t count) {
    if (args.size() != count)
        throw InterpreterError("interpreter: " + name + "() takes " + std::to_string(count) + " arguments, " +
                               std::to_string(args.size()) + " given");
}

// The runtime's sign(), side(), project(), project_step(), saturate(), limit().
template <typename Scalar>
Scalar sign(Scalar x) {
    return x > Scalar(0) ? Scalar(1) : (x < Scalar(0) ? Scalar(-1) : Scalar(0));
}

template <typename Scalar>
Scalar side(Scalar x) {
    return x < Scalar(0) ? Scalar(-1) : Scalar(1);
}

template <typename Scalar>
Scalar project(Scalar rate, Scalar estimate, Scalar low, Scalar high) {
    const bool stopped = (estimate >= high && rate >= Scalar(0)) || (estimate <= low && rate <= Scalar(0));
    return stopped ? Scalar(0) : rate;
}

template <typename Scalar>
Scalar project_step(Scalar estimate, Scalar increment, Scalar low, Scalar high) {
    const Scalar next = estimate + project(increment, estimate, low, high);
    if (next > high && estimate <= high) return high;
    if (next < low && estimate >= low) return low;
    return next;
}

template <typename Scalar>
Scalar saturate(Scalar x, Scalar lo, Scalar hi) {
    return x < lo ? lo : (x > hi ? hi : x);
}

template <typename Scalar>
bool limit(Scalar& u, Scalar low, Scalar high) {
    if (u < low) {
        u = low;
        return true;
    }
    if (u > high) {
        u = high;
        return true;
    }
    return false;
}

// all_finite(v, more...): x - x summed from -0 over every entry of every
// argument in order, 0 when all are finite.
template <typename Scalar>
bool all_finite(const std::vector<V<Scalar>>& args) {
    if (args.empty()) throw InterpreterError("interpreter: all_finite() of nothing");
    Scalar sum = Scalar(-0.0);
    for (const V<Scalar>& a : args) {
        if (a.kind != Type::Kind::scalar && a.kind != Type::Kind::vector)
            throw InterpreterError("interpreter: all_finite() of " + a.kind_name());
        if (a.kind == Type::Kind::scalar) sum += a.number - a.number;
        for (Scalar x : a.numbers) sum += x - x;
    }
    return sum == Scalar(0);
}

template <typename Scalar>
const V<Scalar>& matrix_argument(const std::vector<V<Scalar>>& args, size_t i, int rows, int cols, const char* what) {
    const V<Scalar>& m = args[i];
    if (m.kind != Type::Kind::matrix || m.rows != rows || m.cols != cols)
        throw InterpreterError(std::string("interpreter: zero_order_hold(): ") + what + " is " + m.kind_name() +
                               ", not a matrix of " + std::to_string(rows) + " x " + std::to_string(cols));
    return m;
}

// The runtime's zero_order_hold(A, B, h, Ad, Bd): scaling and squaring of the
// augmented exponential, 12 Taylor terms, the same loops in the same order.
template <typename Scalar>
void zero_order_hold(std::vector<V<Scalar>>& args) {
    need<Scalar>("zero_order_hold", args, 5);
    if (args[0].kind != Type::Kind::matrix) throw InterpreterError("interpreter: zero_order_hold(): A is " + args[0].kind_name());
    const int N = args[0].rows, M = args[1].cols;
    const V<Scalar>& Am = matrix_argument(args, 0, N, N, "A");
    const V<Scalar>& Bm = matrix_argument(args, 1, N, M, "B");
    matrix_argument(args, 3, N, N, "Ad");
    matrix_argument(args, 4, N, M, "Bd");
    const Scalar h = args[2].as_scalar();
    const auto A = [&](int i, int j) { return Am.numbers[static_cast<size_t>(i * N + j)]; };
    const auto B = [&](int i, int j) { return Bm.numbers[static_cast<size_t>(i * M + j)]; };
    std::vector<Scalar> Ad(static_cast<size_t>(N * N), Scalar(0)), Bd(static_cast<size_t>(N * M), Scalar(0));
    const auto at = [](std::vector<Scalar>& m, int cols, int i, int j) -> Scalar& { return m[static_cast<size_t>(i * cols + j)]; };
    Scalar norm = Scalar(0);
    for (int i = 0; i < N; ++i) {
        Scalar row = Scalar(0);
        for (int j = 0; j < N; ++j) row += std::abs(A(i, j) * h);
        for (int j = 0; j < M; ++j) row += std::abs(B(i, j) * h);
        norm = row > norm ? row : norm;
    }
    int squarings = 0;
    Scalar scale = h;
    while (norm > Scalar(0.5) && squarings < 60) norm /= Scalar(2), scale /= Scalar(2), ++squarings;
    std::vector<Scalar> term(static_cast<size_t>(N * N), Scalar(0)), next = term;
    for (int i = 0; i < N; ++i) at(term, N, i, i) = Scalar(1);
    Ad = term;
    for (int k = 1; k <= 12; ++k) {
        const Scalar inverse_k = Scalar(1) / static_cast<Scalar>(k);
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < M; ++j) {
                Scalar sum = Scalar(0);
                for (int l = 0; l < N; ++l) sum += at(term, N, i, l) * B(l, j);
                at(Bd, M, i, j) += sum * scale * inverse_k;
            }
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < N; ++j) {
                Scalar sum = Scalar(0);
                for (int l = 0; l < N; ++l) sum += at(term, N, i, l) * A(l, j);
                at(next, N, i, j) = sum * scale * inverse_k;
            }
        term = next;
        for (int i = 0; i < N * N; ++i) Ad[static_cast<size_t>(i)] += term[static_cast<size_t>(i)];
    }
    for (int s = 0; s < squarings; ++s) {
        std::vector<Scalar> Q(static_cast<size_t>(N * M), Scalar(0));
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < M; ++j) {
                Scalar sum = at(Bd, M, i, j);
                for (int l = 0; l < N; ++l) sum += at(Ad, N, i, l) * at(Bd, M, l, j);
                at(Q, M, i, j) = sum;
            }
        for (int i = 0; i < N; ++i)
            for (int j = 0; j < N; ++j) {
                Scalar sum = Scalar(0);
                for (int l = 0; l < N; ++l) sum += at(Ad, N, i, l) * at(Ad, N, l, j);
                at(next, N, i, j) = sum;
            }
        Ad = next;
        Bd = Q;
    }
    args[3] = V<Scalar>::matrix(N, N, std::move(Ad));
    args[4] = V<Scalar>::matrix(N, M, std::move(Bd));
}

// The runtime's hold_step(Ad, Bd, z, w): Ad z + Bd w, row by row.
template <typename Scalar>
V<Scalar> hold_step(const std::vector<V<Scalar>>& args) {
    need<Scalar>("hold_step", args, 4);
    const V<Scalar>&z = args[2], &w = args[3];
    if (z.kind != Type::Kind::vector || w.kind != Type::Kind::vector)
        throw InterpreterError("interpreter: hold_step() of " + z.kind_name() + " and " + w.kind_name());
    const int N = z.rows, M = w.rows;
    const V<Scalar>& Ad = args[0];
    const V<Scalar>& Bd = args[1];
    if (Ad.kind != Type::Kind::matrix || Ad.rows != N || Ad.cols != N || Bd.kind != Type::Kind::matrix || Bd.rows != N ||
        Bd.cols != M)
        throw InterpreterError("interpreter: hold_step(): the matrices do not fit the vectors");
    std::vector<Scalar> out(static_cast<size_t>(N), Scalar(0));
    for (int i = 0; i < N; ++i) {
        Scalar sum = Scalar(0);
        for (int j = 0; j < N; ++j) sum += Ad.numbers[static_cast<size_t>(i * N + j)] * z.numbers[static_cast<size_t>(j)];
        for (int j = 0; j < M; ++j) sum += Bd.numbers[static_cast<size_t>(i * M + j)] * w.numbers[static_cast<size_t>(j)];
        out[static_cast<size_t>(i)] = sum;
    }
    return V<Scalar>::vector(std::move(out));
}

// x + s*k, entry by entry, as the runtime's Vector operators compute it.
template <typename Scalar>
std::vector<Scalar> plus_scaled(const std::vector<Scalar>& x, Scalar s, const std::vector<Scalar>& k) {
    std::vector<Scalar> out = x;
    for (size_t i = 0; i < out.size(); ++i) out[i] += s * k[i];
    return out;
}

template <typename Scalar>
std::vector<Scalar> rate_at(const Rate<Scalar>& rate, const std::vector<Scalar>& x, const std::string& name) {
    V<Scalar> r = rate(V<Scalar>::vector(x));
    if (r.kind != Type::Kind::vector || r.numbers.size() != x.size())
        throw InterpreterError("interpreter: " + name + "(): the rate is " + r.kind_name() + ", not a vector of " +
                               std::to_string(x.size()));
    return r.numbers;
}

// The runtime's heun_step(rate, t, x, h) and rk4_step(): the same stages,
// the same sums in the same order (the rate does not read t).
template <typename Scalar>
V<Scalar> integrate(const std::string& name, std::vector<V<Scalar>>& args, const Rate<Scalar>& rate) {
    need<Scalar>(name, args, 3);
    if (!rate) throw InterpreterError("interpreter: " + name + "() without its rate");
    if (args[1].kind != Type::Kind::vector) throw InterpreterError("interpreter: " + name + "() of " + args[1].kind_name());
    const std::vector<Scalar>& x = args[1].numbers;
    const Scalar h = args[2].as_scalar();
    std::vector<Scalar> out = x;
    if (name == "heun_step") {
        const std::vector<Scalar> k1 = rate_at(rate, x, name), k2 = rate_at(rate, plus_scaled(x, h, k1), name);
        const Scalar half = h / Scalar(2);
        for (size_t i = 0; i < x.size(); ++i) out[i] += half * (k1[i] + k2[i]);
        return V<Scalar>::vector(std::move(out));
    }
    const Scalar half = h / Scalar(2);
    const std::vector<Scalar> k1 = rate_at(rate, x, name), k2 = rate_at(rate, plus_scaled(x, half, k1), name),
                              k3 = rate_at(rate, plus_scaled(x, half, k2), name), k4 = rate_at(rate, plus_scaled(x, h, k3), name);
    const Scalar sixth = h / Scalar(6);
    for (size_t i = 0; i < x.size(); ++i) out[i] += sixth * (k1[i] + Scalar(2) * k2[i] + Scalar(2) * k3[i] + k4[i]);
    return V<Scalar>::vector(std::move(out));
}

// The table's functions as the generated code computes them in Scalar:
// <cmath>'s overloads (sqrtf in float, ...), the runtime's sin and cos, and
// its kernels. Not the table's `value`, which is NumericForm's: it makes
// sign(NaN) and side(NaN) NaN (an undefined point stays undefined), where
// the runtime gives 0 and 1.
template <typename Scalar>
Scalar in_code(const std::string& name, const std::vector<Scalar>& x) {
    using F = Scalar (*)(const std::vector<Scalar>&);
    static const std::map<std::string, F> table = {
        {"sin", [](const std::vector<Scalar>& a) { return ctrlgen::sin(a[0]); }},
        {"cos", [](const std::vector<Scalar>& a) { return ctrlgen::cos(a[0]); }},
        {"tan", [](const std::vector<Scalar>& a) { return std::tan(a[0]); }},
        {"asin", [](const std::vector<Scalar>& a) { return std::asin(a[0]); }},
        {"acos", [](const std::vector<Scalar>& a) { return std::acos(a[0]); }},
        {"atan", [](const std::vector<Scalar>& a) { return std::atan(a[0]); }},
        {"atan2", [](const std::vector<Scalar>& a) { return std::atan2(a[0], a[1]); }},
        {"exp", [](const std::vector<Scalar>& a) { return std::exp(a[0]); }},
        {"log", [](const std::vector<Scalar>& a) { return std::log(a[0]); }},
        {"sinh", [](const std::vector<Scalar>& a) { return std::sinh(a[0]); }},
        {"cosh", [](const std::vector<Scalar>& a) { return std::cosh(a[0]); }},
        {"tanh", [](const std::vector<Scalar>& a) { return std::tanh(a[0]); }},
        {"sqrt", [](const std::vector<Scalar>& a) { return std::sqrt(a[0]); }},
        {"pow", [](const std::vector<Scalar>& a) { return std::pow(a[0], a[1]); }},
        {"abs", [](const std::vector<Scalar>& a) { return std::abs(a[0]); }},
        {"sign", [](const std::vector<Scalar>& a) { return sign(a[0]); }},
        {"side", [](const std::vector<Scalar>& a) { return side(a[0]); }},
        {"project", [](const std::vector<Scalar>& a) { return project(a[0], a[1], a[2], a[3]); }},
        {"project_step", [](const std::vector<Scalar>& a) { return project_step(a[0], a[1], a[2], a[3]); }},
    };
    const auto it = table.find(name);
    if (it == table.end()) throw InterpreterError("interpreter: " + name + "() of the function table is not computed here (lower/calls.cpp)");
    return it->second(x);
}

// A function of the table (which says it exists and its arity).
template <typename Scalar>
Scalar table_value(const FunctionEntry& f, const std::vector<V<Scalar>>& args) {
    need<Scalar>(f.name, args, f.arity);
    std::vector<Scalar> a;
    for (const V<Scalar>& v : args) a.push_back(v.as_scalar());
    return in_code<Scalar>(f.name, a);
}

template <typename Scalar>
Scalar scalar_of(const std::vector<V<Scalar>>& args, size_t i) {
    return args[i].as_scalar();
}

}  // namespace

const std::vector<size_t>& written_arguments(const std::string& name) {
    static const std::vector<size_t> none, limit{0}, hold{3, 4};
    if (name == "limit") return limit;
    if (name == "zero_order_hold") return hold;
    return none;
}

bool integrates(const std::string& name) { return name == "heun_step" || name == "rk4_step"; }

template <typename Scalar>
Value<Scalar> evaluate_call(const std::string& name, std::vector<Value<Scalar>>& args, const Rate<Scalar>& rate) {
    const auto at = [&](size_t i) { return scalar_of(args, i); };
    if (const FunctionEntry* f = find_function(name)) return V<Scalar>::scalar(table_value(*f, args));
    if (name == "saturate") {
        need<Scalar>(name, args, 3);
        return V<Scalar>::scalar(saturate(at(0), at(1), at(2)));
    }
    if (name == "limit") {
        need<Scalar>(name, args, 3);
        Scalar u = at(0);
        const bool limited = limit(u, at(1), at(2));
        args[0] = V<Scalar>::scalar(u);
        return V<Scalar>::boolean(limited);
    }
    if (name == "all_finite") return V<Scalar>::boolean(all_finite(args));
    if (name == "zero_order_hold") {
        zero_order_hold(args);
        return V<Scalar>::none();
    }
    if (name == "hold_step") return hold_step(args);
    if (integrates(name)) return integrate(name, args, rate);
    throw InterpreterError("interpreter: no function or kernel `" + name + "`");
}

template Value<float> evaluate_call(const std::string&, std::vector<Value<float>>&, const Rate<float>&);
template Value<double> evaluate_call(const std::string&, std::vector<Value<double>>&, const Rate<double>&);

}  // namespace ctrlgen::lower
