// Nonlinear output feedback of a rotor in voltage-driven electromagnets with
// a slight bias (Liu and He, sections 3-4). The rotor is linear in the
// magnetic forces, dx/dt = A x + B F; a linear controller per force,
// F*_k = K_k(s) y_k, stabilises it with only the positions measured. Every
// opposing pair of coils delivers its share of F* with the least copper
// loss: one coil at the bias, the other above it. The coil voltages then
// come from backstepping on V = zeta' P zeta + sum_m L_m e_m^2 / 2 (eq. 29,
// 43), e_m = xi_m - xi*_m, with every term of dV/dt that multiplies an
// unmeasured velocity absorbed by completing the square with -|zeta|^2:
//
//   dV/dt = -|zeta - q/2|^2 - sum_m (c_m + R_m) e_m^2,
//
// the closed form after (31), so that the law reads the positions, the coil
// currents and its own states only. The generator derives every piece from
// the model: which state each input drives and its inductance L_m = 1/g_m;
// each coil's force alpha_m (xi_m + bias_m)^2 along a constant direction of
// the forces; the pairs; A and B; the allocation and its switching surface
// (checked to deliver F*, to be continuous where the surface is crossed and
// to keep both currents at or above the bias); the total derivative of xi*
// along the closed loop split into L xi*' = w' z + v (z the unmeasured
// velocities); the law, and dV/dt against its closed form.
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/zero_test.hpp"
#include "symbolic/canonical.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/linear_controller.hpp"
#include "synthesis/methods.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <random>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// A coil: the input that drives it, its current (a state) and the output
// that measures it; L = 1/g; its force alpha (xi + bias)^2 along `direction`
// (one entry per force, the first nonzero one 1).
struct Coil {
    size_t input = 0, state = 0, output = 0;
    ex inductance, alpha, bias;
    std::vector<ex> direction;
};

// Two coils pulling along the same direction in opposite senses: `plus`
// (alpha > 0) and `minus`. Their pair force p = alpha+ (xi+ + b+)^2 +
// alpha- (xi- + b-)^2; the forces are F = sum over pairs direction p.
struct Pair {
    size_t plus = 0, minus = 0;
};

double value(const ex& e, const lst& point) { return value_at(e, point); }

// A number of the design (A, B, P B_c) to 12 significant digits: the
// Lyapunov solve may differ in the last bits between builds, and the
// generated code must not.
double rounded(double v) { return std::strtod(fmt::format("{:.12g}", v).c_str(), nullptr); }  // inf past double, as stod throws

// The point with its numbers exact, so that an expression evaluated there
// with exact arithmetic has one value, whatever the order of its terms (in
// double, that order is GiNaC's, which follows addresses).
lst exact_point(const lst& point) {
    lst out;
    for (const ex& relation : point) {
        const ex value = relation.rhs();
        out.append(relation.lhs() == (is_a<numeric>(value) && ex_to<numeric>(value).is_real()
                                          ? ex(exact_rational(double_of(ex_to<numeric>(value))))
                                          : value));
    }
    return out;
}

// e at an exact point: exact where e is rational there, else evalf of it.
numeric exact_value(const ex& e, const lst& exact) {
    ex v = e.subs(exact);
    if (!is_a<numeric>(v)) v = v.evalf();
    if (!is_a<numeric>(v)) throw std::runtime_error("not numeric at the design point: " + to_text(e));
    return ex_to<numeric>(v);
}

// The states an expression depends on, by index.
std::vector<size_t> states_in(const Model& model, const ex& e) {
    std::vector<size_t> out;
    for (size_t i = 0; i < model.states.size(); ++i)
        if (depends_on(e, lst{model.states[i].symbol})) out.push_back(i);
    return out;
}

ex dot(const std::vector<ex>& a, const std::vector<ex>& b) {
    ex s = 0;
    for (size_t i = 0; i < a.size(); ++i)
        if (!a[i].is_zero() && !b[i].is_zero()) s += a[i] * b[i];
    return s;
}


// The paper's letters, as the code below uses them:
//   xi_m      coil m's current minus its bias (a state); xi*_m its desired value; e_m = xi_m - xi*_m
//   L_m       coil m's inductance, 1/g_m; alpha_m, b_m its force alpha (xi + b)^2 (b: the bias)
//   F, F*     the forces on the rotor (outputs of the model); F* = K(s) y the requested ones
//   D, p, p*  the pairs' directions in the forces, the pair forces p, p* = D^-1 F*
//   s         a pair's switching function: which coil is above the bias
//   zeta      the rotor's states and the K(s) filters' states; A_c, B_c, P: the closed linear
//             loop (19) and its Lyapunov matrix (20)
//   q = q_a + q_b  what multiplies the unmeasured velocities in dV/dt, absorbed by completing
//             the square; w (Theorem 1): the velocity part of L xi*'
//   c_m       the current-error gains of (30)

// A force loop of the spec: the force (an output), the position K reads, the
// range of that position the allocation is checked over.
struct LoopSpec {
    size_t force_output = 0, position_output = 0, position_state = 0;
    double low = 0, high = 0;
    const Value* where = nullptr;
    LinearController K;
};

// What the phases below find about the plant, in the order they find it.
struct Design {
    const Model& model;
    const ControllerKeys& keys;
    lst parameters;                 // the values the design numbers are taken at
    std::string design_text;        // `design = {...}`, for the report
    lst no_disturbance;
    std::vector<Coil> coils;
    std::vector<bool> is_coil;      // per state
    std::vector<size_t> rotor;      // the states that are not coil currents
    lst coils_at_zero;
    std::vector<LoopSpec> loops;
    std::vector<ex> F;              // the forces, one per loop
    size_t nf = 0, nc = 0, nr = 0;  // forces, coils, rotor states
    lst centre;                     // the parameters, the rotor at 0
    std::vector<Pair> pairs;
    matrix D_inverse;
    std::mt19937 random{20261214};
    double force_scale = 0;         // the bias force of one coil: what F* is sampled against
    Eigen::MatrixXd A, B;           // dx/dt = A x + B F for the rotor
    // The parameters A and B depend on (by index into model.parameters), with
    // which of the two: their values are in the design's numbers, not read by the law.
    std::vector<std::pair<size_t, std::string>> design_time;
    RotorLoop loop;                 // the linear loops closed, P

    Design(const Model& m, const ControllerKeys& k) : model(m), keys(k), is_coil(m.states.size(), false) {}
    double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(random); }
    // A random state: positions in the loops' ranges, currents around the bias.
    lst random_point() {
        lst point = parameters;
        for (size_t i = 0; i < model.states.size(); ++i) {
            double x = uniform(-1, 1);
            if (is_coil[i]) {
                for (const Coil& c : coils)
                    if (c.state == i) x = uniform(-0.9, 5) * std::abs(value(c.bias, parameters));
            } else {
                for (const LoopSpec& l : loops)
                    if (l.position_state == i) x = uniform(l.low, l.high);
            }
            point.append(model.states[i].symbol == x);
        }
        return point;
    }
};

size_t output_named(const Design& d, const Value& v, const std::string& key) {
    const std::string name = d.keys.string(v, key);
    for (size_t k = 0; k < d.model.outputs.size(); ++k)
        if (d.model.outputs[k].name == name) return k;
    d.keys.fail(v, key, "unknown output `" + name + "`");
}

// A refusal of what the parameters' values at the design point make of the
// plant: at the `design` key when the controller has one, else at the
// [[controller]].
[[noreturn]] void fail_at_design_point(const Design& d, const std::string& what) {
    if (const Value* design = d.keys.get("design"))
        d.keys.fail(*design, "design", "at the design point " + d.design_text + ": " + what);
    d.keys.fail("at the spec's parameter values: " + what);
}

// The parameter values the numbers of the design (A, B, P) are taken at:
// the spec's, or those of `design = { name = value }` (a spin speed, say).
void read_design_point(Design& d) {
    const Model& model = d.model;
    const ControllerKeys& keys = d.keys;
    lst& parameters = d.parameters;
    std::string& design_text = d.design_text;
        const Value* design = keys.get("design");
        if (design && design->kind != Value::Kind::table) keys.fail(*design, "design", "a table of parameter values, {omega = 1000}");
        for (const Parameter& q : model.parameters) {
            double v = q.value;
            if (design)
                if (const Value* given = design->find(q.name)) {
                    v = keys.number(*given, "design." + q.name);
                    design_text += fmt::format("{}{} = {}", design_text.empty() ? "" : ", ", q.name, v);
                }
            parameters.append(q.symbol == v);
        }
        if (design)
            for (const auto& [name, v] : design->entries)
                if (!model.find(name) || std::none_of(model.parameters.begin(), model.parameters.end(), [&](const Parameter& q) { return q.name == name; }))
                    keys.fail(v, "design", "unknown parameter `" + name + "`");
    // The reader checked the model at the spec's values; a design point
    // (M = 0) can make a divisor of it vanish whatever the state.
    if (design && !design_text.empty())
        if (const auto undefined = undefined_with(model, parameters))
            keys.fail(*design, "design", "the model is undefined at the design point " + design_text + ": " + undefined->owner +
                                             " (" + undefined->where.str() + "): " + describe(*undefined));
    for (const Variable& v : model.disturbances) d.no_disturbance.append(v.symbol == 0);
}

// The coils: each input drives one state's rate, (drift + u) / L.
void find_coils(Design& d) {
    const Model& model = d.model;
    const ControllerKeys& keys = d.keys;
    std::vector<Coil>& coils = d.coils;
    std::vector<bool>& is_coil = d.is_coil;
    for (size_t j = 0; j < model.inputs.size(); ++j) {
        Coil coil;
        coil.input = j;
        std::vector<size_t> driven;
        for (size_t i = 0; i < model.states.size(); ++i)
            if (!model.g(static_cast<unsigned>(i), static_cast<unsigned>(j)).is_zero()) driven.push_back(i);
        const std::string u = model.inputs[j].name;
        if (driven.size() != 1)
            keys.fail(fmt::format("input `{}` must drive one state (its coil's current); it enters {} rates", u, driven.size()));
        coil.state = driven[0];
        const State& current = model.states[coil.state];
        for (size_t j2 = 0; j2 < model.inputs.size(); ++j2)
            if (j2 != j && !model.g(static_cast<unsigned>(coil.state), static_cast<unsigned>(j2)).is_zero())
                keys.fail("d" + current.name + "/dt is driven by `" + u + "` and `" + model.inputs[j2].name + "`: one voltage per coil");
        const ex g = model.g(static_cast<unsigned>(coil.state), static_cast<unsigned>(j));
        coil.inductance = pow(g, -1);
        is_coil[coil.state] = true;
        // The output that measures the current: affine in it, in no other state.
        bool found = false;
        for (size_t k = 0; k < model.outputs.size() && !found; ++k) {
            const ex& h = model.outputs[k].expr;
            const std::vector<size_t> in = states_in(model, h);
            if (in.size() == 1 && in[0] == coil.state && vanishes(diff(h, current.symbol, 2))) coil.output = k, found = true;
        }
        if (!found)
            keys.fail("the current `" + current.name + "` of the coil `" + u +
                      "` drives is not measured: add an [[output]] that is it (plus a constant)");
        coils.push_back(coil);
    }
    if (coils.empty()) keys.fail("the model has no inputs");
    for (const Coil& coil : coils)
        for (size_t i = 0; i < model.states.size(); ++i)
            if (i != coil.state && depends_on(coil.inductance, lst{model.states[i].symbol}) && is_coil[i])
                keys.fail("the inductance of `" + model.inputs[coil.input].name + "` depends on another coil's current");
    for (size_t i = 0; i < model.states.size(); ++i)
        if (!is_coil[i]) d.rotor.push_back(i);
    for (const Coil& c : coils) d.coils_at_zero.append(model.states[c.state].symbol == 0);
}

// The loops: a force (an output of the model) and the position K reads.
void read_loops(Design& d) {
    const Model& model = d.model;
    const ControllerKeys& keys = d.keys;
    std::vector<LoopSpec>& loops = d.loops;
    const std::vector<bool>& is_coil = d.is_coil;
    const Value* loops_value = keys.get("loops");
    if (!loops_value || loops_value->kind != Value::Kind::array || loops_value->items.empty())
        keys.fail("missing key `loops`: an array of {force, output, K, range}, one per force on the rotor");
    for (const Value& item : loops_value->items) {
        keys.check_table(item, "loops", {"force", "output", "K", "range"});
        LoopSpec l;
        l.where = &item;
        const Value* force = item.find("force");
        const Value* output = item.find("output");
        const Value* K = item.find("K");
        const Value* range = item.find("range");
        if (!force || !output || !K || !range) keys.fail(item, "loops", "each loop needs `force`, `output`, `K` and `range`");
        l.force_output = output_named(d, *force, "loops.force");
        l.position_output = output_named(d, *output, "loops.output");
        const long s = model.state_index(model.outputs[l.position_output].expr);
        if (s < 0 || is_coil[static_cast<size_t>(s)])
            keys.fail(*output, "loops.output", "`" + model.outputs[l.position_output].name + "` must be a state of the rotor (a position)");
        l.position_state = static_cast<size_t>(s);
        l.K = read_linear_controller(keys, *K, "loops.K");
        if (range->kind != Value::Kind::array || range->items.size() != 2)
            keys.fail(*range, "loops.range", "[low, high]: the positions the allocation is checked over");
        l.low = keys.number(range->items[0], "loops.range"), l.high = keys.number(range->items[1], "loops.range");
        if (!(l.low < l.high)) keys.fail(*range, "loops.range", "low < high");
        for (const LoopSpec& other : loops)
            if (other.force_output == l.force_output) keys.fail(*force, "loops.force", "force `" + model.outputs[l.force_output].name + "` has two loops");
        loops.push_back(l);
    }
    d.nf = loops.size(), d.nc = d.coils.size(), d.nr = d.rotor.size();
    for (const LoopSpec& l : loops) d.F.push_back(model.outputs[l.force_output].expr);
}

// Each coil's force: alpha (xi + bias)^2 along a constant direction; no
// products of currents; nothing else in F.
void coil_forces(Design& d) {
    const Model& model = d.model;
    const ControllerKeys& keys = d.keys;
    const std::vector<ex>& F = d.F;
    const std::vector<LoopSpec>& loops = d.loops;
    std::vector<Coil>& coils = d.coils;
    const lst& coils_at_zero = d.coils_at_zero;
    const size_t nf = d.nf;
    for (Coil& coil : coils) {
        const realsymbol& xi = model.states[coil.state].symbol;
        std::vector<ex> curvature;
        for (size_t k = 0; k < nf; ++k) {
            for (const Coil& other : coils)
                if (&other != &coil && !vanishes(diff(diff(F[k], xi), model.states[other.state].symbol)))
                    keys.fail("force `" + model.outputs[loops[k].force_output].name + "` has a product of the currents of `" +
                              model.inputs[coil.input].name + "` and `" + model.inputs[other.input].name + "`");
            curvature.push_back(normal(diff(F[k], xi, 2) / 2));
        }
        size_t lead = nf;
        for (size_t k = 0; k < nf && lead == nf; ++k)
            if (!curvature[k].is_zero()) lead = k;
        if (lead == nf) keys.fail("the current of `" + model.inputs[coil.input].name + "` exerts no force");
        coil.alpha = curvature[lead];
        coil.bias = normal(diff(F[lead], xi).subs(coils_at_zero) / (2 * coil.alpha));
        for (size_t k = 0; k < nf; ++k) {
            const ex d = normal(curvature[k] / coil.alpha);
            if (depends_on(d, model.state_symbols()))
                keys.fail("the force of `" + model.inputs[coil.input].name + "` turns with the rotor (" + to_text(d) +
                          "): its direction in the forces must be constant");
            coil.direction.push_back(d);
        }
    }
    for (size_t k = 0; k < nf; ++k) {
        ex rest = F[k];
        for (const Coil& c : coils) rest -= c.direction[k] * c.alpha * pow(model.states[c.state].symbol + c.bias, 2);
        if (!vanishes(rest))
            keys.fail("force `" + model.outputs[loops[k].force_output].name + "` is not a sum of alpha (current + bias)^2 over the coils: " +
                      to_text(normal(rest)) + " is left");
    }
}

// Pairs: same direction, opposite sign of alpha (at the centre).
void find_pairs(Design& d) {
    const Model& model = d.model;
    const ControllerKeys& keys = d.keys;
    const std::vector<Coil>& coils = d.coils;
    std::vector<Pair>& pairs = d.pairs;
    const size_t nf = d.nf, nc = d.nc;
    d.centre = d.parameters;
    for (size_t i : d.rotor) d.centre.append(model.states[i].symbol == 0);
    const lst& centre = d.centre;
    std::vector<bool> paired(nc, false);
    for (size_t a = 0; a < nc; ++a) {
        if (paired[a]) continue;
        for (size_t b = a + 1; b < nc && !paired[a]; ++b) {
            if (paired[b]) continue;
            bool same = true;
            for (size_t k = 0; k < nf; ++k) same = same && vanishes(coils[a].direction[k] - coils[b].direction[k]);
            const double sa = value(coils[a].alpha, centre), sb = value(coils[b].alpha, centre);
            if (same && sa * sb < 0) {
                pairs.push_back(sa > 0 ? Pair{a, b} : Pair{b, a});
                paired[a] = paired[b] = true;
            }
        }
        if (!paired[a]) keys.fail("the coil of `" + model.inputs[coils[a].input].name + "` has no opposing coil (same direction, opposite pull)");
    }
    if (pairs.size() != nf)
        keys.fail(fmt::format("{} coil pairs for {} forces: each force needs its own pair (the allocation inverts the pairs' directions)", pairs.size(), nf));
    matrix D(static_cast<unsigned>(nf), static_cast<unsigned>(nf));
    for (size_t k = 0; k < nf; ++k)
        for (size_t p = 0; p < nf; ++p) D(static_cast<unsigned>(k), static_cast<unsigned>(p)) = coils[pairs[p].plus].direction[k];
    if (D.determinant().is_zero()) keys.fail("the coil pairs' directions do not span the forces");
    d.D_inverse = D.inverse();
}

// The parameters the rotor's A and B depend on: the design point's numbers
// of them are in A, B and P, so the law does not follow them. With `Bt` (B')
// exact at the design point and the residual T_r = rate_r - sum_k B_rk F_k:
// B depends on p when d/dp of dT_r/d(current) is not identically zero with
// the other parameters at the design point (T_r's current terms are (B(p) -
// B) F, zero along p exactly when B does not move with p); A depends on p
// when dT_r/dp is not identically zero with those of B held at the design
// point (T_r is then A x, for every value of the others, zero included:
// J_a omega / J_r with omega = 0 still makes J_a a constant of A).
void find_design_time(Design& d, const matrix& Bt, const std::vector<ex>& rotor_rate) {
    const Model& model = d.model;
    const lst exact = exact_point(d.parameters);  // in model.parameters' order
    std::vector<ex> residual;
    for (size_t r = 0; r < d.nr; ++r) {
        ex t = rotor_rate[r];
        for (size_t k = 0; k < d.nf; ++k) t -= Bt(static_cast<unsigned>(k), static_cast<unsigned>(r)) * d.F[k];
        residual.push_back(t);
    }
    // One weighted sum of the current derivatives per row, not one test per coil.
    auto current_part = [&](const ex& t) {
        ex sum = 0;
        for (size_t m = 0; m < d.nc; ++m) sum += static_cast<int>(m + 1) * diff(t, model.states[d.coils[m].state].symbol);
        return sum;
    };
    std::vector<bool> in_B(model.parameters.size(), false);
    lst B_fixed;
    for (size_t q = 0; q < model.parameters.size(); ++q) {
        lst others;
        for (size_t j = 0; j < model.parameters.size(); ++j)
            if (j != q) others.append(exact.op(j));
        for (size_t r = 0; r < d.nr && !in_B[q]; ++r)
            in_B[q] = !vanishes(diff(current_part(residual[r]), model.parameters[q].symbol).subs(others));
        if (in_B[q]) B_fixed.append(exact.op(q));
    }
    for (size_t q = 0; q < model.parameters.size(); ++q) {
        bool in_A = false;
        for (size_t r = 0; r < d.nr && !in_A && !in_B[q]; ++r)
            in_A = !vanishes(diff(residual[r].subs(B_fixed), model.parameters[q].symbol));
        if (in_B[q] || in_A) d.design_time.push_back({q, in_B[q] ? "B" : "A"});
    }
}

// The rotor: dx/dt = A x + B F, found at the spec's values and checked at
// random points; then the linear loops closed around it, and P.
void rotor_linear_part(Design& d) {
    const Model& model = d.model;
    const ControllerKeys& keys = d.keys;
    const std::vector<Coil>& coils = d.coils;
    const std::vector<size_t>& rotor = d.rotor;
    const std::vector<ex>& F = d.F;
    const size_t nf = d.nf, nc = d.nc, nr = d.nr;
    for (const Coil& c : coils) d.force_scale = std::max(d.force_scale, std::abs(value(c.alpha * c.bias * c.bias, d.centre)));
    if (!(d.force_scale > 0)) keys.fail("the coils have no bias (their force at zero current deviation is zero): section 2.1, the relative degree is not defined");
    std::vector<ex> rotor_rate;
    for (size_t i : rotor) {
        for (size_t j = 0; j < model.inputs.size(); ++j)
            if (!model.g(static_cast<unsigned>(i), static_cast<unsigned>(j)).is_zero())
                keys.fail("d" + model.states[i].name + "/dt depends on the input `" + model.inputs[j].name + "`: the voltages drive the coils only");
        rotor_rate.push_back(model.rate(static_cast<unsigned>(i), 0).subs(d.no_disturbance));
    }
    Eigen::MatrixXd& A = d.A;
    Eigen::MatrixXd& B = d.B;
    A.resize(static_cast<Eigen::Index>(nr), static_cast<Eigen::Index>(nr));
    B.resize(static_cast<Eigen::Index>(nr), static_cast<Eigen::Index>(nf));
    {
        // B from d(rotor rate)/d(current) = B dF/d(current) at a point, in
        // exact arithmetic: the rates are linear in the forces, so B is the
        // same at every point, and exact it is the same in every build and run
        // (least squares in double gave 1e-17 noise where B is zero, and other
        // noise in every run). G' B' = dr' solved by its normal equations.
        const lst point = d.random_point();
        const lst at_exact = exact_point(point);
        matrix G(static_cast<unsigned>(nf), static_cast<unsigned>(nc)), dr(static_cast<unsigned>(nr), static_cast<unsigned>(nc));
        for (unsigned m = 0; m < nc; ++m) {
            const realsymbol& xi = model.states[coils[m].state].symbol;
            for (unsigned k = 0; k < nf; ++k) G(k, m) = exact_value(diff(F[k], xi), at_exact);
            for (unsigned r = 0; r < nr; ++r) dr(r, m) = exact_value(diff(rotor_rate[r], xi), at_exact);
        }
        const matrix normal_matrix = G.mul(G.transpose());
        if (normal_matrix.determinant().is_zero())
            fail_at_design_point(d, "the coils' currents do not determine the rotor's forces there (d force/d current has rank "
                                    "below the number of forces, " + std::to_string(nf) + "): a parameter that sets a lever "
                                    "arm or a coil constant is 0");
        const matrix Bt = normal_matrix.inverse().mul(G).mul(dr.transpose());
        for (unsigned r = 0; r < nr; ++r)
            for (unsigned k = 0; k < nf; ++k) B(r, k) = rounded(double_of(ex_to<numeric>(Bt(k, r))));
        for (size_t r = 0; r < nr; ++r) {
            ex linear = rotor_rate[r];
            // The exact B, not the rounded one: what rounding leaves of B F has
            // the bias forces' stiffness in it, 1e-9 entries of A that couple
            // the loops (and P with them) where nothing does.
            for (size_t k = 0; k < nf; ++k) linear -= Bt(static_cast<unsigned>(k), static_cast<unsigned>(r)) * F[k];
            for (size_t i = 0; i < nr; ++i)
                A(r, i) = rounded(double_of(exact_value(diff(linear, model.states[rotor[i]].symbol), at_exact)));
            for (int trial = 0; trial < 5; ++trial) {
                const lst at = d.random_point();
                double expected = 0, scale = std::abs(value(rotor_rate[r], at));
                for (size_t i = 0; i < nr; ++i) {
                    const double term = A(r, i) * value(model.states[rotor[i]].symbol, at);
                    expected += term, scale += std::abs(term);
                }
                for (size_t k = 0; k < nf; ++k) scale += std::abs(B(r, k) * value(F[k], at));
                if (!(std::abs(value(linear, at) - expected) <= 1e-9 * scale + 1e-300))
                    keys.fail("d" + model.states[rotor[r]].name + "/dt = " + to_text(rotor_rate[r]) +
                              " is not linear in the rotor's states and the forces (the virtual inputs)");
            }
        }
        find_design_time(d, Bt, rotor_rate);
    }
    std::vector<Loop> design_loops;
    for (const LoopSpec& l : d.loops) {
        const auto force = static_cast<Eigen::Index>(&l - d.loops.data());
        const auto position = static_cast<Eigen::Index>(std::find(rotor.begin(), rotor.end(), l.position_state) - rotor.begin());
        design_loops.push_back(Loop{l.K, force, position, l.where});
    }
    d.loop = closed_loop(keys, "loops", A, B, design_loops);
    for (size_t l = 0; l < nf; ++l) d.loops[l].K = d.loop.loops[l].K;  // the realisation the law runs
}

// The two branches of a pair at a requested pair force: the active coil
// above the bias, the other at it.
ex branch(const std::vector<Coil>& coils, const Pair& pair, bool plus_active, const ex& p_star) {
    const Coil &on = coils[plus_active ? pair.plus : pair.minus], &off = coils[plus_active ? pair.minus : pair.plus];
    return -on.bias + sqrt((p_star - off.alpha * pow(off.bias, 2)) / on.alpha);
}

// The current allocation: pair forces requested, p* = D^-1 F*, and each
// pair's switching function s = p* - (p* on the switching surface).
struct Allocation {
    std::string switching = "bias";                  // the surface: both coils at the bias, or the paper's f* = 0
    std::vector<ex> pair_star, pair_bias, switch_value;
};

// The allocation and its checks, at random positions in the ranges and pair
// forces around the bias force: it delivers p*, it is continuous across the
// switching surface, and the active current is at or above the bias (then
// the least sum of xi^2 with xi >= 0 that delivers p*: raising the idle coil
// would need the active one higher still).
Allocation allocate(Design& d, const std::vector<ex>& force_star) {
    const Model& model = d.model;
    const ControllerKeys& keys = d.keys;
    const std::vector<Coil>& coils = d.coils;
    const std::vector<Pair>& pairs = d.pairs;
    const std::vector<size_t>& rotor = d.rotor;
    const size_t nf = d.nf;
    const double force_scale = d.force_scale;
    const Value* loops_value = keys.get("loops");
    Allocation allocation;
    std::string& switching = allocation.switching;
    if (const Value* v = keys.get("switching")) {
        switching = keys.string(*v, "switching");
        if (switching != "bias" && switching != "zero_force")
            keys.fail(*v, "switching", "`bias` (the surface where both coils are at the bias, the default) or `zero_force` (the paper's f* = 0)");
    }
    std::vector<ex>& pair_star = allocation.pair_star;
    std::vector<ex>& pair_bias = allocation.pair_bias;
    std::vector<ex>& switch_value = allocation.switch_value;
    pair_star.resize(nf), pair_bias.resize(nf), switch_value.resize(nf);
    for (size_t p = 0; p < nf; ++p) {
        pair_star[p] = 0;
        for (size_t k = 0; k < nf; ++k) pair_star[p] += d.D_inverse(static_cast<unsigned>(p), static_cast<unsigned>(k)) * force_star[k];
        const Coil &plus = coils[pairs[p].plus], &minus = coils[pairs[p].minus];
        pair_bias[p] = plus.alpha * pow(plus.bias, 2) + minus.alpha * pow(minus.bias, 2);
    }
    const realsymbol p_sym("p_star");
    for (size_t p = 0; p < nf; ++p) {
        const Pair& pair = pairs[p];
        const Coil &plus = coils[pair.plus], &minus = coils[pair.minus];
        const std::string names = model.inputs[plus.input].name + "`, `" + model.inputs[minus.input].name;
        const ex surface = switching == "bias" ? pair_bias[p] : ex(0);  // p* on the surface
        // Built once: the trials evaluate them at 200 points.
        const ex plus_branch = branch(coils, pair, true, p_sym), minus_branch = branch(coils, pair, false, p_sym);
        const ex plus_delivers = plus.alpha * pow(plus.bias + plus_branch, 2) + minus.alpha * pow(minus.bias, 2);
        const ex minus_delivers = minus.alpha * pow(minus.bias + minus_branch, 2) + plus.alpha * pow(plus.bias, 2);
        for (int trial = 0; trial < 200; ++trial) {
            const lst point = d.random_point();
            const double bias = value(pair_bias[p], point);
            const double requested = trial == 0 ? value(surface, point) : bias + d.uniform(-30, 30) * force_scale;
            const bool plus_active = requested - value(surface, point) > 0 || (trial == 0);
            lst at = point;
            at.append(p_sym == requested);
            // On the surface: both branches, which must agree.
            if (trial == 0) {
                const double plus_on = value(plus_branch, at), minus_on = value(minus_branch, at);
                const double tolerance = 1e-9 * std::abs(value(plus.bias, point));
                if (!(std::abs(plus_on) <= tolerance && std::abs(minus_on) <= tolerance)) {
                    std::string where;
                    for (size_t i : rotor) where += fmt::format("{}{} = {:.3g}", where.empty() ? "" : ", ", model.states[i].name, value(model.states[i].symbol, point));
                    keys.fail(switching == "bias" ? *loops_value : *keys.get("switching"), switching == "bias" ? "loops" : "switching",
                              fmt::format("the desired currents of `{}` jump where the switching surface is crossed (at {}: "
                                          "from ({:.4g}, 0) to (0, {:.4g}) A), so V = zeta' P zeta + sum L e^2/2 would jump; "
                                          "the continuous surface is where both coils are at the bias (switching = \"bias\")",
                                          names, where, plus_on, minus_on));
                }
                continue;
            }
            const double active = value(plus_active ? plus_branch : minus_branch, at);
            const Coil& on = plus_active ? plus : minus;
            const double delivered = value(plus_active ? plus_delivers : minus_delivers, at);
            if (!(std::abs(delivered - requested) <= 1e-9 * (std::abs(requested) + force_scale)))
                throw std::logic_error("the allocation does not deliver the requested force");
            if (!(active >= -1e-12 * std::abs(value(on.bias, point))))
                keys.fail(*keys.get("switching"), "switching",
                          fmt::format("the desired current of `{}` falls below the bias ({:.4g} A at a requested pair force {:.4g} N): "
                                      "not the least copper loss with both currents at or above the bias; use switching = \"bias\"",
                                      model.inputs[on.input].name, active, requested));
        }
        switch_value[p] = pair_star[p] - surface;
    }

    return allocation;
}

// The report: the coils found, the loops' design, the allocation, dV/dt.
void report(Law& law, const Design& d, const Allocation& allocated) {
    const Model& model = d.model;
    const std::vector<Coil>& coils = d.coils;
    const std::vector<Pair>& pairs = d.pairs;
    const RotorLoop& loop = d.loop;
    const Eigen::MatrixXd& A = d.A;
    const Eigen::MatrixXd& B = d.B;
    const std::string& design_text = d.design_text;
    const std::vector<ex>& pair_star = allocated.pair_star;
    const std::vector<ex>& switch_value = allocated.switch_value;
    const size_t nf = d.nf, nr = d.nr;
    std::string coil_text;
    for (const Coil& c : coils)
        coil_text += (coil_text.empty() ? "" : "; ") + model.inputs[c.input].name + " drives " + model.states[c.state].name +
                     " with L = " + to_text(c.inductance) + ", force " + to_text(c.alpha) + " (" + model.states[c.state].name + " + " +
                     to_text(c.bias) + ")^2";
    law.report.push_back({"Coils, from the model: " + coil_text + ".", {}});
    std::string lyapunov_text = "P of A_c' P + P A_c + I = 0 (20) at the spec's values; eigenvalues of A_c:";
    const Eigen::VectorXcd poles = loop.Ac.eigenvalues();
    for (Eigen::Index i = 0; i < poles.size(); ++i) lyapunov_text += fmt::format(" {:.4g}{:+.4g}i", poles(i).real(), poles(i).imag());
    if (!design_text.empty()) lyapunov_text = "Designed at " + design_text + ". " + lyapunov_text;
    // Theorem 1's constants, for a single loop of d2y/dt2 = f/M (the coil
    // terms of dV/dt are then -M b_c f_e x2-wise and P_bar = P - (M/2) I).
    if (nf == 1 && nr == 2 && A(0, 1) == 1 && B(0, 0) == 0 && B(1, 0) > 0) {
        const double mass = 1 / B(1, 0);
        const Eigen::MatrixXd P_bar = loop.P - 0.5 * mass * Eigen::MatrixXd::Identity(loop.P.rows(), loop.P.cols());
        const Eigen::VectorXd bc = loop.Bc.col(0);
        lyapunov_text += fmt::format(". Theorem 1: P_bar = P - (M/2) I with M = {:.6g}, lambda = |P_bar b_c|^2 = {:.6g}, "
                                     "kappa = b_c' P_bar b_c = {:.6g}",
                                     mass, (P_bar * bc).squaredNorm(), bc.dot(P_bar * bc));
    }
    law.report.push_back({lyapunov_text + ".", {}});
    std::vector<std::pair<std::string, ex>> allocation;
    for (size_t p = 0; p < nf; ++p) {
        const Coil &plus = coils[pairs[p].plus], &minus = coils[pairs[p].minus];
        allocation.push_back({"s_{" + std::to_string(p + 1) + "}", switch_value[p]});
        allocation.push_back({"\\xi^*_{" + model.inputs[plus.input].name + "}\\ (s > 0)", branch(coils, pairs[p], true, pair_star[p])});
        allocation.push_back({"\\xi^*_{" + model.inputs[minus.input].name + "}\\ (s \\le 0)", branch(coils, pairs[p], false, pair_star[p])});
    }
    law.report.push_back({"Desired currents (the other coil of each pair at the bias), checked to deliver F*, to be continuous "
                          "on the switching surface and to stay at or above the bias:",
                          allocation});
    law.report.push_back({"Along the closed loop: dV/dt = -|zeta - q/2|^2 - sum_m (c_m + R_m) e_m^2 <= 0 "
                          "(checked by the chain rule at random states).",
                          {}});
}

}  // namespace

Law output_feedback_backstepping(const Model& model, const ControllerRequest& request, Analyses&) {
    const ControllerKeys keys(model, request, {"loops", "c", "switching", "design"});
    Design d(model, keys);
    read_design_point(d);
    find_coils(d);
    read_loops(d);
    coil_forces(d);
    find_pairs(d);
    rotor_linear_part(d);

    const lst& parameters = d.parameters;
    const lst& no_disturbance = d.no_disturbance;
    const std::string& design_text = d.design_text;
    const std::vector<Coil>& coils = d.coils;
    const std::vector<size_t>& rotor = d.rotor;
    std::vector<LoopSpec>& loops = d.loops;
    const std::vector<Pair>& pairs = d.pairs;
    const matrix& D_inverse = d.D_inverse;
    const RotorLoop& loop = d.loop;
    const double force_scale = d.force_scale;
    const size_t nf = d.nf, nc = d.nc, nr = d.nr;

    // The law: measurements (model order), gains, the loops' states.
    Law law;
    law.name = request.name;
    law.method = request.method;
    law.doc = "output feedback by backstepping with a linear loop per force and minimum-power switching currents" +
              (design_text.empty() ? std::string() : " (designed at " + design_text + ")");
    law.reads_outputs = true;
    for (const auto& [q, matrix_name] : d.design_time) {
        const Parameter& par = model.parameters[q];
        const double at = double_of(ex_to<numeric>(parameters.op(q).rhs()));
        add_design_time(law, par, at,
                        fmt::format("in the rotor's {} (dx/dt = A x + B F), and so in the Lyapunov matrix P of the closed linear "
                                    "loops (20){}",
                                    matrix_name, at != par.value ? ", at the controller's `design` point" : ""));
    }
    std::vector<size_t> measured_outputs;
    for (const LoopSpec& l : loops) measured_outputs.push_back(l.position_output);
    for (const Coil& c : coils) measured_outputs.push_back(c.output);
    std::sort(measured_outputs.begin(), measured_outputs.end());
    lst measured;  // measured state == expression in the measurement symbols
    std::vector<bool> is_measured(model.states.size(), false);
    for (size_t k : measured_outputs) {
        const Output& o = model.outputs[k];
        law.measurements.push_back(Variable{o.name, realsymbol(o.name), "", "measured output", o.where, std::nullopt});
        const ex y = law.measurements.back().symbol;
        const size_t s = states_in(model, o.expr)[0];
        const realsymbol& x = model.states[s].symbol;
        const ex a = diff(o.expr, x);
        measured.append(x == (y - o.expr.subs(x == 0)) / a);
        is_measured[s] = true;
    }
    std::vector<size_t> unmeasured;  // the rotor's velocities
    for (size_t i : rotor)
        if (!is_measured[i]) unmeasured.push_back(i);
    for (const Coil& c : coils) {
        law.plant_inputs.push_back(model.inputs[c.input].name);
        law.plant_input_symbols.push_back(model.inputs[c.input].symbol);
    }
    std::vector<double> gain_values(nc, 0);
    {
        const Value* v = keys.get("c");
        if (!v) keys.fail("missing key `c`: the coils' gains c_m > 0 (one number for all, or one per input)");
        if (v->kind == Value::Kind::array) {
            if (v->items.size() != nc) keys.fail(*v, "c", fmt::format("{} numbers, one per input", nc));
            for (size_t m = 0; m < nc; ++m) gain_values[m] = keys.number(v->items[m], "c");
        } else {
            std::fill(gain_values.begin(), gain_values.end(), keys.number(*v, "c"));
        }
        for (double g : gain_values)
            if (!(g > 0)) keys.fail(*v, "c", "the gains must be positive");
    }
    std::vector<ex> gain;
    for (size_t m = 0; m < nc; ++m)
        gain.push_back(add_parameter(law, "c_" + model.inputs[coils[m].input].name, gain_values[m],
                                     "gain of the current error of `" + model.inputs[coils[m].input].name + "`, c in (30)"));
    std::vector<ex> zeta;  // rotor states, then the loops' states
    for (size_t i : rotor) zeta.push_back(model.states[i].symbol);
    std::vector<ex> force_star(nf), zeta_rate_k;
    lst k_rates;
    for (size_t l = 0; l < nf; ++l) {
        const LinearController& K = loops[l].K;
        const ex y = model.states[loops[l].position_state].symbol;
        std::vector<ex> xk;
        for (Eigen::Index i = 0; i < K.A.rows(); ++i) {
            const std::string name = nf == 1 ? fmt::format("xk{}", i + 1) : fmt::format("xk_{}_{}", model.outputs[loops[l].force_output].name, i + 1);
            xk.push_back(add_state(law, name, 0, "state of K(s) of `" + model.outputs[loops[l].force_output].name + "`, eq. (17)"));
            // K with integral action (a pole at s = 0) holds while a coil's
            // voltage is at its limit, so that it does not wind up.
            law.states.back().integrates = K.A.fullPivLu().rank() < K.A.rows();
        }
        force_star[l] = 0;
        for (Eigen::Index i = 0; i < K.A.rows(); ++i) {
            ex rate = exact_decimal(K.b(i)) * y;
            for (Eigen::Index j = 0; j < K.A.rows(); ++j)
                if (K.A(i, j) != 0) rate += exact_decimal(K.A(i, j)) * xk[static_cast<size_t>(j)];
            zeta.push_back(xk[static_cast<size_t>(i)]);
            zeta_rate_k.push_back(rate);
            if (K.c(i) != 0) force_star[l] += exact_decimal(K.c(i)) * xk[static_cast<size_t>(i)];
        }
    }
    const size_t nz = zeta.size();

    // A random point of the closed loop: the plant's states and the law's,
    // the filters' at requested forces of a few times the bias force.
    auto closed_loop_point = [&]() {
        lst point = d.random_point();
        for (const ControllerState& z : law.states)
            point.append(z.symbol == d.uniform(-3, 3) * force_scale / std::max(1e-300, loops[0].K.c.cwiseAbs().maxCoeff()));
        return point;
    };

    const Allocation allocated = allocate(d, force_star);
    const std::string& switching = allocated.switching;
    const std::vector<ex>& pair_bias = allocated.pair_bias;
    const std::vector<ex>& switch_value = allocated.switch_value;

    // Signals: the requested forces, the switching functions.
    auto signal = [&](const std::string& name, const ex& e, const std::string& doc) {
        law.signals.push_back({name, realsymbol(name), e, doc});
        return ex(law.signals.back().symbol);
    };
    std::vector<ex> f_star_signal, s_signal, s_expression;
    for (size_t k = 0; k < nf; ++k) {
        const std::string name = nf == 1 ? "f_star" : "f_star_" + model.outputs[loops[k].force_output].name;
        f_star_signal.push_back(signal(name, force_star[k], "requested `" + model.outputs[loops[k].force_output].name + "` = K(s) " +
                                                               model.outputs[loops[k].position_output].name + ", eq. (17)"));
    }
    for (size_t p = 0; p < nf; ++p) {
        ex in_signals = 0;
        for (size_t k = 0; k < nf; ++k) in_signals += D_inverse(static_cast<unsigned>(p), static_cast<unsigned>(k)) * f_star_signal[k];
        in_signals -= switching == "bias" ? pair_bias[p] : ex(0);
        const std::string name = nf == 1 ? "s" : fmt::format("s{}", p + 1);
        s_expression.push_back(in_signals.subs(measured));
        s_signal.push_back(signal(name, s_expression.back(),
                                  "switching function of `" + model.inputs[coils[pairs[p].plus].input].name + "`/`" +
                                      model.inputs[coils[pairs[p].minus].input].name + "`: > 0 drives the first above the bias"));
    }

    // The desired currents in one continuous formula (both branches: the
    // square of the active current is bias^2 + s/alpha, the idle one's the
    // bias^2), for the Output: what the currents are steered to.
    std::vector<ex> xi_star_signal(nc), xi_star_argument(nc);  // xi* = -b + sqrt(its argument)
    // The root of a pair whose coils share the bias: the active coil's
    // xi* + b (the idle one's xi* is 0), one square root for both coils,
    // sqrt(b^2 + (s + |s|)/(2 alpha+) + (|s| - s)/(-2 alpha-)) (one of the
    // two is 0); then xi*+- = (1 +- sign s)/2 (root - b).
    std::vector<ex> pair_root(nf);
    auto name_xi_star = [&](size_t m, const ex& e) {
        const std::string& u = model.inputs[coils[m].input].name;
        xi_star_signal[m] = signal("xi_star_" + u, e, "desired current of `" + u + "` minus the bias, eq. (23)-(24)");
    };
    if (switching != "bias") throw std::logic_error("the allocation's checks passed a switching surface other than the bias");
    for (size_t p = 0; p < nf; ++p) {
        const Coil &plus = coils[pairs[p].plus], &minus = coils[pairs[p].minus];
        for (bool plus_side : {true, false}) {
            const size_t m = plus_side ? pairs[p].plus : pairs[p].minus;
            const Coil& c = coils[m];
            const ex push = plus_side ? s_signal[p] : -s_signal[p];
            xi_star_argument[m] = (pow(c.bias, 2) + (push + abs(push)) / (2 * (plus_side ? c.alpha : -c.alpha))).subs(measured);
        }
        if (!vanishes(plus.bias - minus.bias)) continue;
        const ex side = sign(s_signal[p]), bias = plus.bias.subs(measured);
        // Both arguments less one b^2: the idle coil's push part is 0.
        const ex argument = xi_star_argument[pairs[p].plus] + xi_star_argument[pairs[p].minus] - pow(bias, 2);
        pair_root[p] = signal(nf == 1 ? "root" : fmt::format("root{}", p + 1), sqrt(argument),
                              "xi* + bias of the active coil of `" + model.inputs[plus.input].name + "`/`" +
                                  model.inputs[minus.input].name + "` (the idle one's xi* is 0): one square root per pair");
        name_xi_star(pairs[p].plus, (1 + side) / 2 * (pair_root[p] - bias));
        name_xi_star(pairs[p].minus, (1 - side) / 2 * (pair_root[p] - bias));
    }
    for (size_t m = 0; m < nc; ++m)
        if (xi_star_signal[m].is_zero()) name_xi_star(m, -coils[m].bias.subs(measured) + sqrt(xi_star_argument[m]));

    // Along the closed loop: d/dt of a function of the plant's and the law's states.
    auto time_derivative = [&](const ex& e) {
        ex rate = 0;
        for (size_t i = 0; i < model.states.size(); ++i) {
            const ex d = derivative(e, model.states[i].symbol);
            if (!d.is_zero()) rate += d * model.rate(static_cast<unsigned>(i), 0).subs(no_disturbance);
        }
        for (size_t i = 0; i < law.states.size(); ++i) {
            const ex d = derivative(e, law.states[i].symbol);
            if (!d.is_zero()) rate += d * zeta_rate_k[i];
        }
        if (depends_on(rate, model.input_symbols())) throw std::logic_error("a desired current's rate depends on the inputs");
        return rate;
    };
    lst velocities_zero;
    for (size_t i : unmeasured) velocities_zero.append(model.states[i].symbol == 0);
    auto velocity_part = [&](const ex& e) {  // coefficients of the unmeasured states, one per zeta entry
        std::vector<ex> part(nz, ex(0));
        for (size_t i : unmeasured) {
            const size_t at = static_cast<size_t>(std::find(rotor.begin(), rotor.end(), i) - rotor.begin());
            part[at] = derivative(e, model.states[i].symbol).subs(velocities_zero);
        }
        return part;
    };
    std::vector<std::vector<double>> PBc(nz, std::vector<double>(nf));
    const Eigen::MatrixXd PB = loop.P * loop.Bc;
    // Each entry to 12 digits of its column's largest: what the solve leaves
    // below that is rounding noise (1e-40 where the entry is zero), which
    // would print as constants outside float's range and change with the build.
    for (size_t k = 0; k < nf; ++k) {
        const double scale = PB.col(static_cast<Eigen::Index>(k)).cwiseAbs().maxCoeff();
        for (size_t i = 0; i < nz; ++i) {
            const double v = PB(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k));
            PBc[i][k] = std::abs(v) < 1e-12 * scale ? 0.0 : rounded(v);
        }
    }

    // The law in one piece, valid on both sides of every switching surface:
    // the active current's square is bias^2 + s/alpha, the idle one's bias^2,
    // so xi* = -bias + sqrt(bias^2 + max(+-s, 0)/|alpha|) for both coils of
    // a pair (max(s, 0) = (s + |s|)/2). Its derivatives, where s != 0, are
    // those of the active branch and zero; V is continuous where s = 0.
    {
        std::vector<ex> xi_star(nc, ex(0));
        for (size_t p = 0; p < nf; ++p)
            for (bool plus_side : {true, false}) {
                const size_t m = plus_side ? pairs[p].plus : pairs[p].minus;
                const Coil& c = coils[m];
                const ex push = plus_side ? switch_value[p] : -switch_value[p];
                xi_star[m] = -c.bias + sqrt(pow(c.bias, 2) + (push + abs(push)) / (2 * (plus_side ? c.alpha : -c.alpha)));
            }
        const std::string name = "regular";
        // The pieces of dV/dt, in the states (velocities included).
        std::vector<ex> e(nc), A_part(nz, ex(0)), B_part(nz, ex(0));
        std::vector<std::vector<ex>> qa(nc), qb(nc);
        std::vector<ex> h(nc), h_drive(nc), dissipation(nc);
        std::vector<std::vector<ex>> drive_velocity_part(nc), inductance_velocity_part(nc);  // of L dxi/dt - u and of dL/dt
        std::vector<std::vector<ex>> coil_velocity_part(nc), star_velocity_part(nc);  // per zeta entry, nonzero at velocities
        for (size_t m = 0; m < nc; ++m) {
            const Coil& c = coils[m];
            const ex& xi = model.states[c.state].symbol;
            e[m] = xi - xi_star[m];
            const ex L = c.inductance;
            const ex drive = (L * model.f(static_cast<unsigned>(c.state), 0)).subs(no_disturbance);  // L dxi/dt - u
            const ex L_xi_star_rate = L * time_derivative(xi_star[m]);
            const ex L_rate = time_derivative(L);
            // f_e = sum_m phi_m e_m exactly: alpha ((xi + b)^2 - (xi* + b)^2) = alpha (xi + xi* + 2 b) e.
            std::vector<ex> phi(nf);
            for (size_t k = 0; k < nf; ++k) phi[k] = c.direction[k] * c.alpha * (xi + xi_star[m] + 2 * c.bias);
            qa[m] = coil_velocity_part[m] = velocity_part(drive + L_rate * e[m] / 2);
            drive_velocity_part[m] = velocity_part(drive), inductance_velocity_part[m] = velocity_part(L_rate);
            star_velocity_part[m] = velocity_part(L_xi_star_rate);
            qb[m] = velocity_part(-L_xi_star_rate);
            for (size_t i = 0; i < nz; ++i) {
                ex pb = 0;
                for (size_t k = 0; k < nf; ++k)
                    if (PBc[i][k] != 0) pb += 2 * exact_decimal(PBc[i][k]) * phi[k];
                qa[m][i] += pb;
                A_part[i] += e[m] * qa[m][i];
                B_part[i] += e[m] * qb[m][i];
            }
            const ex drive_measured = drive.subs(velocities_zero);
            h_drive[m] = drive_measured;
            h[m] = drive_measured - L_xi_star_rate.subs(velocities_zero);
            // The coil's own damping (-R e^2): kept, not cancelled.
            const ex own = normal(derivative(drive_measured, ex_to<symbol>(xi)));
            dissipation[m] = depends_on(own, model.state_symbols()) || value(own, parameters) > 0 ? ex(0) : own;
        }
        std::vector<ex> u(nc);
        for (size_t m = 0; m < nc; ++m)
            u[m] = -h[m] + dissipation[m] * e[m] - dot(qa[m], A_part) / 4 - dot(qb[m], A_part) / 2 - dot(qb[m], B_part) / 4 - gain[m] * e[m];
        // The law as firmware computes it. L dxi*/dt by the chain rule through
        // the law's own quantities, not expanded: each of f*, s and xi* has its
        // rate along the closed loop as a measured part and the coefficients of
        // the unmeasured velocities, named in turn, so that a rate costs about
        // what its quantity does (expanded, as u above for the checks, it is
        // many times larger). Then per coil e, phi, the measured drive h and
        // the coefficients of each velocity in the coil's own terms (g) and in
        // L xi*' (w, Theorem 1); per force f_e = sum direction phi e (28);
        // q_a = 2 P B_c f_e + sum e g and q_b = -sum e w, each once; and the
        // voltages, whose P B_c part goes through the forces as well:
        // q_a' (2 P B_c direction phi) = phi direction' (2 B_c' P q_a).
        std::vector<ex> u_law(nc);
        {
            const size_t nv = unmeasured.size();
            struct Rate {
                ex measured;
                std::vector<ex> velocity;  // per unmeasured velocity
            };
            std::vector<std::pair<ex, Rate>> rates;  // of the symbols the law's quantities are written in
            lst varying;                             // every symbol that changes along the closed loop
            for (const Variable& y : law.measurements) varying.append(y.symbol);
            for (const ControllerState& z : law.states) varying.append(z.symbol);
            auto rate_of = [&](const ex& e) {
                for (const ex& x : symbols_of(e))
                    if (depends_on(x, varying) && std::none_of(rates.begin(), rates.end(), [&](const auto& r) { return r.first.is_equal(x); }))
                        throw std::logic_error("the rate of " + to_text(x) + " along the closed loop is not known");
                Rate r{0, std::vector<ex>(nv, ex(0))};
                for (const auto& [x, known] : rates) {
                    const ex d = derivative(e, ex_to<symbol>(x));
                    if (d.is_zero()) continue;
                    r.measured += d * known.measured;
                    for (size_t j = 0; j < nv; ++j) r.velocity[j] += d * known.velocity[j];
                }
                return r;
            };
            // Names a quantity's rate: its measured part and its velocity coefficients as signals.
            auto named_rate = [&](const ex& quantity, const Rate& r) {
                const std::string q = ex_to<symbol>(quantity).get_name();
                Rate named{0, std::vector<ex>(nv, ex(0))};
                if (!r.measured.is_zero())
                    named.measured = signal("d" + q + "_dt", r.measured, "d" + q + "/dt along the closed loop, the velocities' terms left out");
                for (size_t j = 0; j < nv; ++j) {
                    const std::string v = model.states[unmeasured[j]].name;
                    if (!r.velocity[j].is_zero())
                        named.velocity[j] = signal("d" + q + "_d" + v, r.velocity[j], "coefficient of " + v + " in d" + q + "/dt");
                }
                rates.push_back({quantity, named});
                varying.append(quantity);
            };
            // The law's states and the positions: their rates from the loops and the model.
            for (size_t i = 0; i < law.states.size(); ++i)
                rates.push_back({law.states[i].symbol, Rate{zeta_rate_k[i].subs(measured), std::vector<ex>(nv, ex(0))}});
            lst velocity_symbols;
            for (size_t z : unmeasured) velocity_symbols.append(model.states[z].symbol);
            auto measurement_of = [&](size_t output) {  // law.measurements are the measured outputs in order
                return static_cast<size_t>(std::find(measured_outputs.begin(), measured_outputs.end(), output) - measured_outputs.begin());
            };
            for (const LoopSpec& loop_spec : loops) {  // the positions (the currents' rates have the voltages in them)
                const ex rate = time_derivative(model.outputs[loop_spec.position_output].expr);
                Rate r{rate.subs(velocities_zero).subs(measured), {}};
                for (size_t z : unmeasured) {
                    const ex coefficient = derivative(rate, model.states[z].symbol);
                    if (depends_on(coefficient, velocity_symbols)) throw std::logic_error("a position's rate is not affine in the velocities");
                    r.velocity.push_back(coefficient.subs(measured));
                }
                rates.push_back({law.measurements[measurement_of(loop_spec.position_output)].symbol, r});
            }
            for (size_t k = 0; k < nf; ++k) named_rate(f_star_signal[k], rate_of(force_star[k]));
            for (size_t p = 0; p < nf; ++p) named_rate(s_signal[p], rate_of(s_expression[p]));
            // xi* = -b + sqrt(a): dxi*/dt = a' / (2 (xi* + b)) - b'.
            // The root of a pair whose coils share the bias: xi*_+ + xi*_- + b,
            // the active coil's (the idle one's xi* is 0). The idle coil's a'
            // is 0 (max(+-s, 0) and its derivative vanish on its side), so its
            // 1/(2 root) may be the active one's: one division per pair.
            std::vector<ex> root(nc);
            for (size_t m = 0; m < nc; ++m) root[m] = xi_star_signal[m] + coils[m].bias.subs(measured);
            for (size_t p = 0; p < nf; ++p)
                if (!pair_root[p].is_zero()) root[pairs[p].plus] = root[pairs[p].minus] = pair_root[p];
            std::vector<Rate> xi_star_rate(nc), argument_rate(nc), bias_rate(nc);
            for (size_t m = 0; m < nc; ++m) {
                const ex bias = coils[m].bias.subs(measured);
                const Rate &a = argument_rate[m] = rate_of(xi_star_argument[m]), &b = bias_rate[m] = rate_of(bias);
                const ex half_over_root = 1 / (2 * root[m]);
                xi_star_rate[m].measured = a.measured * half_over_root - b.measured;
                for (size_t j = 0; j < nv; ++j) xi_star_rate[m].velocity.push_back(a.velocity[j] * half_over_root - b.velocity[j]);
            }

            auto named = [&](const std::string& n, const ex& e) { return signal(n, e.subs(measured), ""); };
            std::vector<ex> E(nc), Phi(nc), H(nc), Own(nc);
            std::vector<std::vector<ex>> G(nc, std::vector<ex>(nz, ex(0))), W(nc, std::vector<ex>(nz, ex(0)));
            // g per velocity over phi where every one is a constant; empty where one is not.
            std::vector<std::vector<ex>> phi_multiple(nc, std::vector<ex>(nz, ex(0)));
            // A coil whose quantities depend on the positions through one
            // combination (its gap, x_G + l theta_y): every velocity
            // coefficient of the coil is that combination's rate, c (1, l),
            // times one number, so g and w are computed at the first velocity
            // only and the voltages read c' q once per combination.
            std::vector<std::vector<ex>> along(nc);  // c per zeta entry, empty where the coil has no such combination
            std::vector<size_t> first(nc, nz);
            for (size_t m = 0; m < nc; ++m) {
                const std::vector<ex>& l_part = inductance_velocity_part[m];
                for (size_t i = 0; i < nz && first[m] == nz; ++i)
                    if (!l_part[i].is_zero()) first[m] = i;
                if (first[m] == nz) continue;
                std::vector<ex> c(nz, ex(0));
                bool parallel = true;
                for (size_t i = 0; i < nz && parallel; ++i) {
                    if (l_part[i].is_zero() && coil_velocity_part[m][i].is_zero() && star_velocity_part[m][i].is_zero()) continue;
                    c[i] = l_part[i] / l_part[first[m]];
                    parallel = !depends_on(c[i], model.state_symbols()) &&
                               vanishes(coil_velocity_part[m][i] - c[i] * coil_velocity_part[m][first[m]]) &&
                               vanishes(star_velocity_part[m][i] - c[i] * star_velocity_part[m][first[m]]);
                }
                if (parallel) along[m] = c;
            }
            for (size_t m = 0; m < nc; ++m) {
                const std::string u = model.inputs[coils[m].input].name;
                const ex xi = model.states[coils[m].state].symbol;
                const ex L = coils[m].inductance.subs(measured);
                E[m] = named("e_" + u, xi - xi_star_signal[m]);
                law.signals.back().doc = "current error of `" + u + "`: xi - xi*";
                Phi[m] = named("phi_" + u, coils[m].alpha * (xi + xi_star_signal[m] + 2 * coils[m].bias));
                law.signals.back().doc = "f_e = sum over coils of direction * phi * e, eq. (28)";
                H[m] = named("h_" + u, h_drive[m].subs(measured) - L * xi_star_rate[m].measured);
                law.signals.back().doc = "the measured part of L dxi/dt - u - L dxi*/dt (-R xi - v of Theorem 1)";
                // Named here, with the coil's other values, so that e and h need not live until the voltages.
                Own[m] = signal("own_" + u, -H[m] + (dissipation[m] - gain[m]) * E[m], "the coil's own part of its voltage, -h - (c + R) e");
                for (size_t j = 0; j < nv; ++j) {
                    const size_t z = unmeasured[j];
                    const size_t i = static_cast<size_t>(std::find(rotor.begin(), rotor.end(), z) - rotor.begin());
                    const std::string v = model.states[z].name;
                    if (!along[m].empty() && i != first[m]) continue;
                    if (!coil_velocity_part[m][i].is_zero()) {
                        G[m][i] = named("g_" + u + "_" + v, simplify(drive_velocity_part[m][i] + inductance_velocity_part[m][i] * E[m] / 2));
                        law.signals.back().doc = "coefficient of " + v + " in the coil's own terms of dV/dt, over e";
                        // A force from the co-energy (L' i^2/2) makes g = -L' (xi + xi* + 2 b)/2
                        // a constant times phi: then the law reads phi, and g stays a diagnostic.
                        if (phi_multiple[m].size() == nz) {
                            const ex g = drive_velocity_part[m][i] + inductance_velocity_part[m][i] * (xi - xi_star_signal[m]) / 2;
                            const ex ratio = normal(without_definitions(g / (coils[m].alpha * (xi + xi_star_signal[m] + 2 * coils[m].bias))));
                            if (depends_on(ratio, varying) || depends_on(ratio, model.state_symbols()))
                                phi_multiple[m].clear();
                            else
                                phi_multiple[m][i] = ratio;
                        }
                    }
                    if (!star_velocity_part[m][i].is_zero()) {
                        // L dxi*/dt's coefficient, L a'/(2 root) - L b', with L taken into
                        // each term of a': there L = 2k/gap cancels the gap^2 of 1/alpha.
                        const ex& a_v = argument_rate[m].velocity[j];
                        ex L_a_v = 0;
                        if (is_a<add>(a_v))
                            for (const ex& term : a_v) L_a_v += L * term;
                        else
                            L_a_v = L * a_v;
                        W[m][i] = named("w_" + u + "_" + v, L_a_v / (2 * root[m]) - L * bias_rate[m].velocity[j]);
                        law.signals.back().doc = "coefficient of " + v + " in L dxi*/dt (w of Theorem 1)";
                    }
                }
                if (!along[m].empty())
                    for (size_t i = 0; i < nz; ++i)
                        if (i != first[m]) {
                            G[m][i] = along[m][i] * G[m][first[m]], W[m][i] = along[m][i] * W[m][first[m]];
                            if (phi_multiple[m].size() == nz) phi_multiple[m][i] = along[m][i] * phi_multiple[m][first[m]];
                        }
                if (phi_multiple[m].size() == nz)
                    for (size_t i = 0; i < nz; ++i) G[m][i] = phi_multiple[m][i] * Phi[m];
            }
            std::vector<ex> force_error(nf, ex(0));
            // sum e g at velocity i through the forces' f_e: where every coil's g
            // is c phi and c = sum_k t_k direction_k for constants t (the
            // velocity's share of each force), sum e g = sum_k t_k f_e_k, no
            // product per coil.
            auto in_force_errors = [&](size_t i) -> std::optional<ex> {
                lst equations, unknowns;
                std::vector<realsymbol> share;
                for (size_t k = 0; k < nf; ++k) share.emplace_back(fmt::format("share{}", k)), unknowns.append(share.back());
                for (size_t m = 0; m < nc; ++m) {
                    if (phi_multiple[m].size() != nz) return std::nullopt;
                    ex combination = 0;
                    for (size_t k = 0; k < nf; ++k) combination += coils[m].direction[k] * share[k];
                    equations.append(combination == phi_multiple[m][i]);
                }
                ex solved;
                try {
                    solved = lsolve(equations, unknowns);
                } catch (const std::exception&) {
                    return std::nullopt;
                }
                if (!is_a<lst>(solved) || solved.nops() != nf) return std::nullopt;
                for (const ex& equation : equations)
                    if (!vanishes((equation.lhs() - equation.rhs()).subs(solved))) return std::nullopt;
                ex sum = 0;
                for (size_t k = 0; k < nf; ++k) {
                    const ex t = ex(share[k]).subs(solved);
                    if (depends_on(t, unknowns)) return std::nullopt;  // a free share: the directions are dependent
                    sum += t * force_error[k];
                }
                return sum;
            };
            // With several pairs, whose coils pull along one direction each: the
            // sums per pair first, phi e of its two coils and e w (the coils of
            // a pair share their gap, so one w per pair and velocity), and the
            // forces' and the velocities' sums of those, so that each product
            // is added once, not once per force it enters.
            std::vector<ex> pair_error(nf), pair_rate(nf);
            auto same_direction = [&](const Pair& pair) {
                for (size_t k = 0; k < nf; ++k)
                    if (!vanishes(coils[pair.plus].direction[k] - coils[pair.minus].direction[k])) return false;
                return true;
            };
            auto same_combination = [&](const Pair& pair) {
                const std::vector<ex>&a = along[pair.plus], &b = along[pair.minus];
                if (a.empty() || b.empty() || first[pair.plus] != first[pair.minus]) return false;
                for (size_t i = 0; i < nz; ++i)
                    if (!vanishes(a[i] - b[i])) return false;
                return true;
            };
            for (size_t p = 0; p < nf && nf > 1; ++p) {
                const Pair& pair = pairs[p];
                const std::string name = model.inputs[coils[pair.plus].input].name + "_" + model.inputs[coils[pair.minus].input].name;
                if (same_direction(pair))
                    pair_error[p] = signal("f_e_" + name, Phi[pair.plus] * E[pair.plus] + Phi[pair.minus] * E[pair.minus],
                                           "phi e of `" + model.inputs[coils[pair.plus].input].name + "` and `" +
                                               model.inputs[coils[pair.minus].input].name + "`: the pair's part of f_e");
                const size_t i = first[pair.plus];
                if (same_combination(pair) && !(W[pair.plus][i].is_zero() && W[pair.minus][i].is_zero()))
                    pair_rate[p] = signal("ew_" + name, E[pair.plus] * W[pair.plus][i] + E[pair.minus] * W[pair.minus][i],
                                          "e w of the pair at its first velocity: the pair's part of q_b there, over -1");
            }
            for (size_t k = 0; k < nf; ++k) {
                ex sum = 0;
                std::vector<bool> counted(nc, false);
                for (size_t p = 0; p < nf; ++p)
                    if (!pair_error[p].is_zero() && !coils[pairs[p].plus].direction[k].is_zero()) {
                        sum += coils[pairs[p].plus].direction[k] * pair_error[p];
                        counted[pairs[p].plus] = counted[pairs[p].minus] = true;
                    }
                for (size_t m = 0; m < nc; ++m)
                    if (!counted[m] && !coils[m].direction[k].is_zero()) sum += coils[m].direction[k] * Phi[m] * E[m];
                const std::string force = model.outputs[loops[k].force_output].name;
                force_error[k] = signal(nf == 1 ? "f_e" : "f_e_" + force, sum, "`" + force + "` of f_e = sum direction phi e, eq. (28)");
            }
            // q_a at the velocities (where the coils' own terms enter): the law
            // needs it there only; elsewhere q_a = 2 P B_c f_e, and its part
            // of 2 B_c' P q_a is 4 (P B_c)' (P B_c) f_e over those rows.
            std::vector<ex> A_sum(nz, ex(0)), B_sum(nz, ex(0)), coil_part(nz, ex(0));
            for (size_t i = 0; i < nz; ++i) {
                ex a = 0, b = 0;
                std::vector<bool> counted(nc, false);
                for (size_t p = 0; p < nf; ++p)
                    if (!pair_rate[p].is_zero()) {
                        b -= along[pairs[p].plus][i] * pair_rate[p];
                        counted[pairs[p].plus] = counted[pairs[p].minus] = true;
                    }
                for (size_t m = 0; m < nc; ++m) {
                    coil_part[i] += E[m] * G[m][i];
                    if (!counted[m]) b -= E[m] * W[m][i];
                }
                if (coil_part[i].is_zero()) continue;
                const std::optional<ex> through = in_force_errors(i);
                if (through) coil_part[i] = *through;
                for (size_t k = 0; k < nf; ++k)
                    if (PBc[i][k] != 0) a += 2 * exact_decimal(PBc[i][k]) * force_error[k];
                const std::string at = i < nr ? model.states[rotor[i]].name : law.states[i - nr].name;
                A_sum[i] = signal("qa_" + at, a + coil_part[i], "component " + at + " of q_a = 2 P B_c f_e + sum e g");
                // A combination of the f_e: the law reads it as one, so that its
                // numbers merge with those of bpq and the voltages (a diagnostic name).
                if (through) A_sum[i] = a + coil_part[i];
                if (!b.is_zero()) B_sum[i] = signal("qb_" + at, b, "component " + at + " of q_b = -sum e w");
            }
            std::vector<ex> force_share(nf, ex(0));  // 2 B_c' P q_a: what q_a' 2 P B_c direction phi is per unit phi direction
            bool in_force_errors_only = true;  // q_a read as combinations of the f_e: so is 2 B_c' P q_a
            for (size_t i = 0; i < nz; ++i) in_force_errors_only = in_force_errors_only && !is_a<symbol>(A_sum[i]);
            for (size_t k = 0; k < nf; ++k) {
                ex sum = 0;
                for (size_t j = 0; j < nf; ++j) {
                    numeric product = 0;  // 4 (P B_c)' (P B_c) over the rows without coil terms, exact in the rounded entries
                    for (size_t i = 0; i < nz; ++i)
                        if (coil_part[i].is_zero()) product += 4 * exact_decimal(PBc[i][k]) * exact_decimal(PBc[i][j]);
                    if (!product.is_zero()) sum += product * force_error[j];
                }
                for (size_t i = 0; i < nz; ++i)
                    if (PBc[i][k] != 0 && !coil_part[i].is_zero()) sum += 2 * exact_decimal(PBc[i][k]) * A_sum[i];
                const std::string force = model.outputs[loops[k].force_output].name;
                force_share[k] = signal(nf == 1 ? "bpq" : "bpq_" + force, sum, "`" + force + "` of 2 B_c' P q_a");
                if (in_force_errors_only) force_share[k] = sum;
            }
            // w' (q_a/2 + q_b/4): the sum per velocity, named, is the same for every coil.
            std::vector<ex> q_w(nz, ex(0));
            for (size_t i = 0; i < nz; ++i)
                if (!B_sum[i].is_zero()) {
                    const std::string at = i < nr ? model.states[rotor[i]].name : law.states[i - nr].name;
                    q_w[i] = signal("qw_" + at, A_sum[i] / 2 + B_sum[i] / 4, "q_a/2 + q_b/4 at " + at + ": what each coil's w multiplies");
                }
            for (size_t m = 0; m < nc; ++m) {
                ex through_forces = 0;
                for (size_t k = 0; k < nf; ++k)
                    if (!coils[m].direction[k].is_zero()) through_forces += coils[m].direction[k] * force_share[k];
                // c' q_a and c' q_w where the coil has a combination: the same for the coils that share it.
                const ex w_part = along[m].empty() ? dot(W[m], q_w) : W[m][first[m]] * dot(along[m], q_w);
                if (phi_multiple[m].size() == nz) {  // g = c phi: one product with phi
                    u_law[m] = Own[m] - Phi[m] * (through_forces + dot(phi_multiple[m], A_sum)) / 4 + w_part;
                } else {
                    const ex g_part = along[m].empty() ? dot(G[m], A_sum) : G[m][first[m]] * dot(along[m], A_sum);
                    u_law[m] = Own[m] - (Phi[m] * through_forces + g_part) / 4 + w_part;
                }
            }
        }

        // dV/dt along the closed loop, by the chain rule, against the closed form.
        ex V = 0;
        for (size_t i = 0; i < nz; ++i)
            for (size_t j = 0; j < nz; ++j) {
                const double Pij = loop.P(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
                if (Pij != 0) V += Pij * zeta[i] * zeta[j];
            }
        for (size_t m = 0; m < nc; ++m) V += coils[m].inductance * pow(e[m], 2) / 2;
        ex closed_form = 0;
        for (size_t i = 0; i < nz; ++i) closed_form -= pow(zeta[i] - (A_part[i] + B_part[i]) / 2, 2);
        for (size_t m = 0; m < nc; ++m) closed_form -= (gain[m] - dissipation[m]) * pow(e[m], 2);
        lst with_law;
        for (size_t m = 0; m < nc; ++m) with_law.append(model.inputs[coils[m].input].symbol == u[m]);
        law.lyapunov.push_back(V);
        law.lyapunov_rate.push_back(closed_form);
        // P and the law's numbers are 12-digit roundings of the solve of (20):
        // at the zero test's states (of size 1, a thousand gaps) the rate
        // matches dV/dt to 6.4e-8 of its terms at worst (amb_voltage1, 4).
        law.lyapunov_rate_tolerance = 1e-6;
        {
            // dV/dt = sum over the plant's and the law's states of dV/ds ds/dt.
            std::vector<std::pair<ex, ex>> factors;
            for (size_t i = 0; i < model.states.size(); ++i)
                factors.push_back({derivative(V, model.states[i].symbol),
                                   model.rate(static_cast<unsigned>(i), 0).subs(no_disturbance).subs(with_law)});
            for (size_t i = 0; i < law.states.size(); ++i) factors.push_back({derivative(V, law.states[i].symbol), zeta_rate_k[i]});
            // One numeric form for all of them: they share most of their subexpressions.
            std::vector<ex> terms{closed_form};
            for (const auto& [gradient, state_rate] : factors) terms.push_back(gradient), terms.push_back(state_rate);
            const NumericForm form(terms);
            const std::vector<ex>& variables = form.variables();
            for (int trial = 0; trial < 8; ++trial) {
                lst point = closed_loop_point();
                for (const LawParameter& q : law.parameters) point.append(q.symbol == q.value);
                const std::vector<double> v = form.evaluate(point_values(variables, point));
                double rate = 0, scale = 0;
                for (size_t k = 1; k < v.size(); k += 2) {
                    const double term = v[k] * v[k + 1];
                    rate += term, scale += std::abs(term);
                }
                const double closed = v[0];
                // Not finite: the spec's numbers are beyond double's range
                // for this design (a 1e300 somewhere), which is the spec's to fix.
                if (!std::isfinite(rate) || !std::isfinite(closed))
                    keys.fail(fmt::format("at the spec's values the design's numbers leave double's range (dV/dt = {} "
                                          "along the closed loop): check the units and magnitudes of the parameters",
                                          closed));
                // A disagreement at the rounding level of the design's
                // 12-digit P, amplified by an ill-conditioned loop (a K(s)
                // with K(0) = 0 on a rotor with several forces): the spec's
                // loop, which double cannot confirm; a larger one is a bug.
                if (std::abs(rate - closed) > 1e-8 * scale && std::abs(rate - closed) <= 1e-4 * scale)
                    keys.fail(*keys.get("loops"), "loops",
                              fmt::format("the loops' Lyapunov rate cannot be confirmed in double (dV/dt = {} by the chain "
                                          "rule, {} in closed form): the loop is too ill-conditioned (a K(s) with K(0) = 0, "
                                          "no static stiffness?)",
                                          rate, closed));
                if (!(std::abs(rate - closed) <= 1e-8 * scale) || closed > 0)
                    throw std::logic_error(fmt::format("dV/dt = {} by the chain rule, {} in closed form", rate, closed));
            }
        }
        law.modes.push_back({name, {}, u_law, "one coil of each pair above the bias, the other at it (the signs of the switching functions)"});
        // The law's signals, which see only the measurements, compute the
        // voltages checked above at states whose velocities are random: so
        // the law does not need the unmeasured velocities.
        for (int trial = 0; trial < 4; ++trial) {
            lst point = closed_loop_point();
            lst at = parameters;
            for (const Variable& y : law.measurements) {
                const auto it = std::find_if(model.outputs.begin(), model.outputs.end(), [&](const Output& o) { return o.name == y.name; });
                at.append(y.symbol == value(it->expr, point));
            }
            for (size_t i = 0; i < law.states.size(); ++i) at.append(law.states[i].symbol == value(law.states[i].symbol, point));
            for (const LawParameter& q : law.parameters) at.append(q.symbol == q.value), point.append(q.symbol == q.value);
            const LawValue got = evaluate(law, at);
            for (size_t m = 0; m < nc; ++m) {
                const double want = value(u[m], point);  // at the states
                if (!std::isfinite(want) || !std::isfinite(got.outputs[m]))
                    keys.fail(fmt::format("at the spec's values the law's voltages leave double's range ({} V): check "
                                          "the units and magnitudes of the parameters", want));
                if (!(std::abs(got.outputs[m] - want) <= 1e-8 * (std::abs(want) + 1)))
                    throw std::logic_error(fmt::format("the law's signals give {} V, the derivation {} V", got.outputs[m], want));
            }
        }
    }
    for (size_t i = 0; i < law.states.size(); ++i) law.states[i].derivative = zeta_rate_k[i].subs(measured);

    report(law, d, allocated);
    return law;
}

}  // namespace ctrlgen
