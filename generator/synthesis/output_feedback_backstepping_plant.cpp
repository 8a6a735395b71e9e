// The plant's side of output_feedback_backstepping: the design point, the
// coils and their forces, the pairs, the rotor's linear part and the linear
// loops around it, and the allocation of the requested forces to the coils
// with its checks; and the method's report.
#include "synthesis/output_feedback_backstepping_design.hpp"

#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace ctrlgen::voltage_backstepping {

using namespace GiNaC;

double rounded(double v) { return std::strtod(fmt::format("{:.12g}", v).c_str(), nullptr); }  // inf past double, as stod throws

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

namespace {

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

}  // namespace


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


}  // namespace ctrlgen::voltage_backstepping
