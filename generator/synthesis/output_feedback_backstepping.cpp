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
//
// The method's files: this one (the law: its measurements, gains, the K(s)
// states, the allocation's signals, the pieces of dV/dt and the checks of
// both), output_feedback_backstepping_plant.cpp (the plant's side and the
// allocation), output_feedback_backstepping_voltages.cpp (the voltages as
// firmware computes them) and output_feedback_backstepping_design.hpp.
#include "synthesis/output_feedback_backstepping_design.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/zero_test.hpp"
#include "synthesis/methods.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace ctrlgen {

using namespace GiNaC;

namespace voltage_backstepping {

ex add_signal(Law& law, const std::string& name, const ex& e, const std::string& doc) {
    law.signals.push_back({name, realsymbol(name), e, doc});
    return ex(law.signals.back().symbol);
}

ex time_derivative(const Design& d, const Law& law, const std::vector<ex>& k_rate, const ex& e) {
    const Model& model = d.model;
    ex rate = 0;
    for (size_t i = 0; i < model.states.size(); ++i) {
        const ex de = derivative(e, model.states[i].symbol);
        if (!de.is_zero()) rate += de * model.rate(static_cast<unsigned>(i), 0).subs(d.no_disturbance);
    }
    for (size_t i = 0; i < law.states.size(); ++i) {
        const ex de = derivative(e, law.states[i].symbol);
        if (!de.is_zero()) rate += de * k_rate[i];
    }
    if (depends_on(rate, model.input_symbols())) throw std::logic_error("a desired current's rate depends on the inputs");
    return rate;
}

namespace {

// The law's name, documentation and the parameters whose design point's values are in its numbers.
Law start_law(const Design& d, const ControllerRequest& request) {
    const Model& model = d.model;
    Law law;
    law.name = request.name;
    law.method = request.method;
    law.doc = "output feedback by backstepping with a linear loop per force and minimum-power switching currents" +
              (d.design_text.empty() ? std::string() : " (designed at " + d.design_text + ")");
    law.reads_outputs = true;
    for (const auto& [q, matrix_name] : d.design_time) {
        const Parameter& par = model.parameters[q];
        const double at = double_of(ex_to<numeric>(d.parameters.op(q).rhs()));
        add_design_time(law, par, at,
                        fmt::format("in the rotor's {} (dx/dt = A x + B F), and so in the Lyapunov matrix P of the closed linear "
                                    "loops (20){}",
                                    matrix_name, at != par.value ? ", at the controller's `design` point" : ""));
    }
    return law;
}

// The measurements (the loops' positions and the coils' currents, in the
// model's order) and the inputs the law computes, one per coil.
Measured add_measurements(const Design& d, Law& law) {
    const Model& model = d.model;
    Measured out;
    for (const LoopSpec& l : d.loops) out.outputs.push_back(l.position_output);
    for (const Coil& c : d.coils) out.outputs.push_back(c.output);
    std::sort(out.outputs.begin(), out.outputs.end());
    std::vector<bool> is_measured(model.states.size(), false);
    for (size_t k : out.outputs) {
        const Output& o = model.outputs[k];
        law.measurements.push_back(Variable{o.name, realsymbol(o.name), "", "measured output", o.where, std::nullopt});
        const ex y = law.measurements.back().symbol;
        const size_t s = states_in(model, o.expr)[0];
        const realsymbol& x = model.states[s].symbol;
        const ex a = diff(o.expr, x);
        out.states.append(x == (y - o.expr.subs(x == 0)) / a);
        is_measured[s] = true;
    }
    for (size_t i : d.rotor)
        if (!is_measured[i]) out.unmeasured.push_back(i);
    for (const Coil& c : d.coils) {
        law.plant_inputs.push_back(model.inputs[c.input].name);
        law.plant_input_symbols.push_back(model.inputs[c.input].symbol);
    }
    return out;
}

// The coils' current-error gains c_m of (30): `c`, one number for all or one per input.
std::vector<ex> add_gains(const Design& d, Law& law) {
    const ControllerKeys& keys = d.keys;
    const size_t nc = d.nc;
    std::vector<double> gain_values(nc, 0);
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
    std::vector<ex> gain;
    for (size_t m = 0; m < nc; ++m)
        gain.push_back(add_parameter(law, "c_" + d.model.inputs[d.coils[m].input].name, gain_values[m],
                                     "gain of the current error of `" + d.model.inputs[d.coils[m].input].name + "`, c in (30)"));
    return gain;
}

// The K(s) of each loop as states of the law: zeta, their rates, F* = K(s) y.
LinearLoops add_loop_states(const Design& d, Law& law) {
    const Model& model = d.model;
    const size_t nf = d.nf;
    LinearLoops out;
    for (size_t i : d.rotor) out.zeta.push_back(model.states[i].symbol);
    out.force_star.resize(nf);
    for (size_t l = 0; l < nf; ++l) {
        const LinearController& K = d.loops[l].K;
        const ex y = model.states[d.loops[l].position_state].symbol;
        const std::string force = model.outputs[d.loops[l].force_output].name;
        std::vector<ex> xk;
        for (Eigen::Index i = 0; i < K.A.rows(); ++i) {
            const std::string name = nf == 1 ? fmt::format("xk{}", i + 1) : fmt::format("xk_{}_{}", force, i + 1);
            xk.push_back(add_state(law, name, 0, "state of K(s) of `" + force + "`, eq. (17)"));
            // K with integral action (a pole at s = 0) holds while a coil's
            // voltage is at its limit, so that it does not wind up.
            law.states.back().integrates = K.A.fullPivLu().rank() < K.A.rows();
        }
        out.force_star[l] = 0;
        for (Eigen::Index i = 0; i < K.A.rows(); ++i) {
            ex rate = exact_decimal(K.b(i)) * y;
            for (Eigen::Index j = 0; j < K.A.rows(); ++j)
                if (K.A(i, j) != 0) rate += exact_decimal(K.A(i, j)) * xk[static_cast<size_t>(j)];
            out.zeta.push_back(xk[static_cast<size_t>(i)]);
            out.k_rate.push_back(rate);
            if (K.c(i) != 0) out.force_star[l] += exact_decimal(K.c(i)) * xk[static_cast<size_t>(i)];
        }
    }
    return out;
}

// A random point of the closed loop: the plant's states and the law's,
// the filters' at requested forces of a few times the bias force.
lst closed_loop_point(Design& d, const Law& law) {
    lst point = d.random_point();
    for (const ControllerState& z : law.states)
        point.append(z.symbol == d.uniform(-3, 3) * d.force_scale / std::max(1e-300, d.loops[0].K.c.cwiseAbs().maxCoeff()));
    return point;
}

// The requested forces F* = K(s) y and each pair's switching function, as signals.
void add_request_signals(const Design& d, Law& law, const Measured& measured, const LinearLoops& linear,
                         const Allocation& allocated, AllocationSignals& out) {
    const Model& model = d.model;
    const size_t nf = d.nf;
    for (size_t k = 0; k < nf; ++k) {
        const std::string force = model.outputs[d.loops[k].force_output].name;
        const std::string name = nf == 1 ? "f_star" : "f_star_" + force;
        out.f_star.push_back(add_signal(law, name, linear.force_star[k],
                                        "requested `" + force + "` = K(s) " + model.outputs[d.loops[k].position_output].name + ", eq. (17)"));
    }
    for (size_t p = 0; p < nf; ++p) {
        ex in_signals = 0;
        for (size_t k = 0; k < nf; ++k) in_signals += d.D_inverse(static_cast<unsigned>(p), static_cast<unsigned>(k)) * out.f_star[k];
        in_signals -= allocated.switching == "bias" ? allocated.pair_bias[p] : ex(0);
        const std::string name = nf == 1 ? "s" : fmt::format("s{}", p + 1);
        out.s_expression.push_back(in_signals.subs(measured.states));
        out.s.push_back(add_signal(law, name, out.s_expression.back(),
                                   "switching function of `" + model.inputs[d.coils[d.pairs[p].plus].input].name + "`/`" +
                                       model.inputs[d.coils[d.pairs[p].minus].input].name + "`: > 0 drives the first above the bias"));
    }
}

// The desired currents in one continuous formula (both branches: the
// square of the active current is bias^2 + s/alpha, the idle one's the
// bias^2), for the Output: what the currents are steered to. xi* = -b +
// sqrt(its argument). The root of a pair whose coils share the bias: the
// active coil's xi* + b (the idle one's xi* is 0), one square root for both
// coils, sqrt(b^2 + (s + |s|)/(2 alpha+) + (|s| - s)/(-2 alpha-)) (one of
// the two is 0); then xi*+- = (1 +- sign s)/2 (root - b).
void add_desired_currents(const Design& d, Law& law, const Measured& measured, AllocationSignals& out) {
    const Model& model = d.model;
    const std::vector<Coil>& coils = d.coils;
    const size_t nf = d.nf, nc = d.nc;
    out.xi_star.assign(nc, ex(0)), out.xi_star_argument.assign(nc, ex(0)), out.pair_root.assign(nf, ex(0));
    auto name_xi_star = [&](size_t m, const ex& e) {
        const std::string& u = model.inputs[coils[m].input].name;
        out.xi_star[m] = add_signal(law, "xi_star_" + u, e, "desired current of `" + u + "` minus the bias, eq. (23)-(24)");
    };
    for (size_t p = 0; p < nf; ++p) {
        const Pair& pair = d.pairs[p];
        const Coil &plus = coils[pair.plus], &minus = coils[pair.minus];
        for (bool plus_side : {true, false}) {
            const Coil& c = coils[plus_side ? pair.plus : pair.minus];
            const ex push = plus_side ? out.s[p] : -out.s[p];
            out.xi_star_argument[plus_side ? pair.plus : pair.minus] =
                (pow(c.bias, 2) + (push + abs(push)) / (2 * (plus_side ? c.alpha : -c.alpha))).subs(measured.states);
        }
        if (!vanishes(plus.bias - minus.bias)) continue;
        const ex side = sign(out.s[p]), bias = plus.bias.subs(measured.states);
        // Both arguments less one b^2: the idle coil's push part is 0.
        const ex argument = out.xi_star_argument[pair.plus] + out.xi_star_argument[pair.minus] - pow(bias, 2);
        out.pair_root[p] = add_signal(law, nf == 1 ? "root" : fmt::format("root{}", p + 1), sqrt(argument),
                                      "xi* + bias of the active coil of `" + model.inputs[plus.input].name + "`/`" +
                                          model.inputs[minus.input].name + "` (the idle one's xi* is 0): one square root per pair");
        name_xi_star(pair.plus, (1 + side) / 2 * (out.pair_root[p] - bias));
        name_xi_star(pair.minus, (1 - side) / 2 * (out.pair_root[p] - bias));
    }
    for (size_t m = 0; m < nc; ++m)
        if (out.xi_star[m].is_zero()) name_xi_star(m, -coils[m].bias.subs(measured.states) + sqrt(out.xi_star_argument[m]));
}

// P B_c, each entry to 12 digits of its column's largest: what the solve
// leaves below that is rounding noise (1e-40 where the entry is zero), which
// would print as constants outside float's range and change with the build.
PBcMatrix rounded_PBc(const Design& d, size_t nz) {
    PBcMatrix PBc(nz, std::vector<double>(d.nf));
    const Eigen::MatrixXd PB = d.loop.P * d.loop.Bc;
    for (size_t k = 0; k < d.nf; ++k) {
        const double scale = PB.col(static_cast<Eigen::Index>(k)).cwiseAbs().maxCoeff();
        for (size_t i = 0; i < nz; ++i) {
            const double v = PB(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k));
            PBc[i][k] = std::abs(v) < 1e-12 * scale ? 0.0 : rounded(v);
        }
    }
    return PBc;
}

// The coefficients of the unmeasured velocities in e, one per zeta entry (0 at the others).
std::vector<ex> velocity_part(const Design& d, const Measured& measured, const lst& velocities_zero, size_t nz, const ex& e) {
    std::vector<ex> part(nz, ex(0));
    for (size_t i : measured.unmeasured) {
        const size_t at = static_cast<size_t>(std::find(d.rotor.begin(), d.rotor.end(), i) - d.rotor.begin());
        part[at] = derivative(e, d.model.states[i].symbol).subs(velocities_zero);
    }
    return part;
}

// The desired currents in the states, valid on both sides of every switching
// surface: the active current's square is bias^2 + s/alpha, the idle one's
// bias^2, so xi* = -bias + sqrt(bias^2 + max(+-s, 0)/|alpha|) for both coils
// of a pair (max(s, 0) = (s + |s|)/2). Its derivatives, where s != 0, are
// those of the active branch and zero; V is continuous where s = 0.
std::vector<ex> desired_currents_in_states(const Design& d, const Allocation& allocated) {
    std::vector<ex> xi_star(d.nc, ex(0));
    for (size_t p = 0; p < d.nf; ++p)
        for (bool plus_side : {true, false}) {
            const size_t m = plus_side ? d.pairs[p].plus : d.pairs[p].minus;
            const Coil& c = d.coils[m];
            const ex push = plus_side ? allocated.switch_value[p] : -allocated.switch_value[p];
            xi_star[m] = -c.bias + sqrt(pow(c.bias, 2) + (push + abs(push)) / (2 * (plus_side ? c.alpha : -c.alpha)));
        }
    return xi_star;
}

// The pieces of dV/dt per coil, in the states (velocities included), from
// the desired currents in the states.
CoilTerms coil_terms(const Design& d, const Law& law, const Measured& measured, const LinearLoops& linear,
                     const std::vector<ex>& xi_star, const PBcMatrix& PBc) {
    const Model& model = d.model;
    const size_t nf = d.nf, nc = d.nc, nz = linear.zeta.size();
    lst velocities_zero;
    for (size_t i : measured.unmeasured) velocities_zero.append(model.states[i].symbol == 0);
    auto velocity = [&](const ex& e) { return velocity_part(d, measured, velocities_zero, nz, e); };
    CoilTerms t;
    t.e.resize(nc), t.h.resize(nc), t.h_drive.resize(nc), t.dissipation.resize(nc);
    t.qa.resize(nc), t.qb.resize(nc), t.drive_velocity.resize(nc), t.inductance_velocity.resize(nc);
    t.coil_velocity.resize(nc), t.star_velocity.resize(nc);
    t.A_part.assign(nz, ex(0)), t.B_part.assign(nz, ex(0));
    for (size_t m = 0; m < nc; ++m) {
        const Coil& c = d.coils[m];
        const ex& xi = model.states[c.state].symbol;
        t.e[m] = xi - xi_star[m];
        const ex L = c.inductance;
        const ex drive = (L * model.f(static_cast<unsigned>(c.state), 0)).subs(d.no_disturbance);  // L dxi/dt - u
        const ex L_xi_star_rate = L * time_derivative(d, law, linear.k_rate, xi_star[m]);
        const ex L_rate = time_derivative(d, law, linear.k_rate, L);
        // f_e = sum_m phi_m e_m exactly: alpha ((xi + b)^2 - (xi* + b)^2) = alpha (xi + xi* + 2 b) e.
        std::vector<ex> phi(nf);
        for (size_t k = 0; k < nf; ++k) phi[k] = c.direction[k] * c.alpha * (xi + xi_star[m] + 2 * c.bias);
        t.qa[m] = t.coil_velocity[m] = velocity(drive + L_rate * t.e[m] / 2);
        t.drive_velocity[m] = velocity(drive), t.inductance_velocity[m] = velocity(L_rate);
        t.star_velocity[m] = velocity(L_xi_star_rate);
        t.qb[m] = velocity(-L_xi_star_rate);
        for (size_t i = 0; i < nz; ++i) {
            ex pb = 0;
            for (size_t k = 0; k < nf; ++k)
                if (PBc[i][k] != 0) pb += 2 * exact_decimal(PBc[i][k]) * phi[k];
            t.qa[m][i] += pb;
            t.A_part[i] += t.e[m] * t.qa[m][i];
            t.B_part[i] += t.e[m] * t.qb[m][i];
        }
        const ex drive_measured = drive.subs(velocities_zero);
        t.h_drive[m] = drive_measured;
        t.h[m] = drive_measured - L_xi_star_rate.subs(velocities_zero);
        // The coil's own damping (-R e^2): kept, not cancelled.
        const ex own = normal(derivative(drive_measured, ex_to<symbol>(xi)));
        t.dissipation[m] = depends_on(own, model.state_symbols()) || value(own, d.parameters) > 0 ? ex(0) : own;
    }
    return t;
}

// The voltages in the states, for the checks: u = -h - (c + R) e - q_a' (q_a/4 + q_b/2)_m ... (the completed square).
std::vector<ex> expanded_voltages(const CoilTerms& t, const std::vector<ex>& gain) {
    std::vector<ex> u(t.e.size());
    for (size_t m = 0; m < u.size(); ++m)
        u[m] = -t.h[m] + t.dissipation[m] * t.e[m] - dot(t.qa[m], t.A_part) / 4 - dot(t.qb[m], t.A_part) / 2 -
               dot(t.qb[m], t.B_part) / 4 - gain[m] * t.e[m];
    return u;
}

// dV/dt at one state, by the chain rule (`rate`, `scale` the sum of its
// terms' magnitudes) against its closed form (`closed`).
void check_lyapunov_rate(const ControllerKeys& keys, double rate, double closed, double scale) {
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

// V = zeta' P zeta + sum L e^2/2 (29, 43) and its rate in closed form after
// (31), -|zeta - q/2|^2 - sum (c + R) e^2, into the law; the rate checked
// against dV/dt by the chain rule along the closed loop at random states.
void lyapunov_function(Design& d, Law& law, const LinearLoops& linear, const CoilTerms& t, const std::vector<ex>& gain,
                       const std::vector<ex>& u) {
    const Model& model = d.model;
    const std::vector<ex>& zeta = linear.zeta;
    const size_t nz = zeta.size(), nc = d.nc;
    ex V = 0;
    for (size_t i = 0; i < nz; ++i)
        for (size_t j = 0; j < nz; ++j) {
            const double Pij = d.loop.P(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
            if (Pij != 0) V += Pij * zeta[i] * zeta[j];
        }
    for (size_t m = 0; m < nc; ++m) V += d.coils[m].inductance * pow(t.e[m], 2) / 2;
    ex closed_form = 0;
    for (size_t i = 0; i < nz; ++i) closed_form -= pow(zeta[i] - (t.A_part[i] + t.B_part[i]) / 2, 2);
    for (size_t m = 0; m < nc; ++m) closed_form -= (gain[m] - t.dissipation[m]) * pow(t.e[m], 2);
    lst with_law;
    for (size_t m = 0; m < nc; ++m) with_law.append(model.inputs[d.coils[m].input].symbol == u[m]);
    law.lyapunov.push_back(V);
    law.lyapunov_rate.push_back(closed_form);
    // P and the law's numbers are 12-digit roundings of the solve of (20):
    // at the zero test's states (of size 1, a thousand gaps) the rate
    // matches dV/dt to 6.4e-8 of its terms at worst (amb_voltage1, 4).
    law.lyapunov_rate_tolerance = 1e-6;
    // dV/dt = sum over the plant's and the law's states of dV/ds ds/dt.
    std::vector<std::pair<ex, ex>> factors;
    for (size_t i = 0; i < model.states.size(); ++i)
        factors.push_back({derivative(V, model.states[i].symbol),
                           model.rate(static_cast<unsigned>(i), 0).subs(d.no_disturbance).subs(with_law)});
    for (size_t i = 0; i < law.states.size(); ++i) factors.push_back({derivative(V, law.states[i].symbol), linear.k_rate[i]});
    // One numeric form for all of them: they share most of their subexpressions.
    std::vector<ex> terms{closed_form};
    for (const auto& [gradient, state_rate] : factors) terms.push_back(gradient), terms.push_back(state_rate);
    const NumericForm form(terms);
    const std::vector<ex>& variables = form.variables();
    for (int trial = 0; trial < 8; ++trial) {
        lst point = closed_loop_point(d, law);
        for (const LawParameter& q : law.parameters) point.append(q.symbol == q.value);
        const std::vector<double> v = form.evaluate(point_values(variables, point));
        double rate = 0, scale = 0;
        for (size_t k = 1; k < v.size(); k += 2) {
            const double term = v[k] * v[k + 1];
            rate += term, scale += std::abs(term);
        }
        check_lyapunov_rate(d.keys, rate, v[0], scale);
    }
}

// The law's signals, which see only the measurements, compute the voltages
// checked above at states whose velocities are random: so the law does not
// need the unmeasured velocities.
void check_voltages(Design& d, const Law& law, const std::vector<ex>& u) {
    const Model& model = d.model;
    for (int trial = 0; trial < 4; ++trial) {
        lst point = closed_loop_point(d, law);
        lst at = d.parameters;
        for (const Variable& y : law.measurements) {
            const auto it = std::find_if(model.outputs.begin(), model.outputs.end(), [&](const Output& o) { return o.name == y.name; });
            at.append(y.symbol == value(it->expr, point));
        }
        for (size_t i = 0; i < law.states.size(); ++i) at.append(law.states[i].symbol == value(law.states[i].symbol, point));
        for (const LawParameter& q : law.parameters) at.append(q.symbol == q.value), point.append(q.symbol == q.value);
        const LawValue got = evaluate(law, at);
        for (size_t m = 0; m < d.nc; ++m) {
            const double want = value(u[m], point);  // at the states
            if (!std::isfinite(want) || !std::isfinite(got.outputs[m]))
                d.keys.fail(fmt::format("at the spec's values the law's voltages leave double's range ({} V): check "
                                        "the units and magnitudes of the parameters", want));
            if (!(std::abs(got.outputs[m] - want) <= 1e-8 * (std::abs(want) + 1)))
                throw std::logic_error(fmt::format("the law's signals give {} V, the derivation {} V", got.outputs[m], want));
        }
    }
}

}  // namespace
}  // namespace voltage_backstepping

// The phases: the plant (coils, loops, forces, pairs, the rotor's linear
// part and P), the law's measurements, gains and K(s) states, the
// allocation and its signals, the pieces of dV/dt in the states, the
// voltages the law computes from its signals, and the checks of both.
Law output_feedback_backstepping(const Model& model, const ControllerRequest& request, Analyses&) {
    using namespace voltage_backstepping;
    const ControllerKeys keys(model, request, {"loops", "c", "switching", "design"});
    Design d(model, keys);
    read_design_point(d);
    find_coils(d);
    read_loops(d);
    coil_forces(d);
    find_pairs(d);
    rotor_linear_part(d);

    Law law = start_law(d, request);
    const Measured measured = add_measurements(d, law);
    const std::vector<ex> gain = add_gains(d, law);
    const LinearLoops linear = add_loop_states(d, law);
    const Allocation allocated = allocate(d, linear.force_star);
    AllocationSignals signals;
    add_request_signals(d, law, measured, linear, allocated, signals);
    if (allocated.switching != "bias") throw std::logic_error("the allocation's checks passed a switching surface other than the bias");
    add_desired_currents(d, law, measured, signals);

    const PBcMatrix PBc = rounded_PBc(d, linear.zeta.size());
    const CoilTerms terms = coil_terms(d, law, measured, linear, desired_currents_in_states(d, allocated), PBc);
    const std::vector<ex> u = expanded_voltages(terms, gain);
    const std::vector<ex> u_law = firmware_voltages(d, law, measured, linear, signals, terms, gain, PBc);
    lyapunov_function(d, law, linear, terms, gain, u);
    law.modes.push_back({"regular", {}, u_law, "one coil of each pair above the bias, the other at it (the signs of the switching functions)"});
    check_voltages(d, law, u);
    for (size_t i = 0; i < law.states.size(); ++i) law.states[i].derivative = linear.k_rate[i].subs(measured.states);

    report(law, d, allocated);
    return law;
}

}  // namespace ctrlgen
