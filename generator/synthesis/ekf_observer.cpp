// The `ekf` observer: a discrete extended Kalman filter on the model's
// states, from the measured outputs and the inputs held over the period.
//
// - Prediction: Heun's step of the model's rate with u held (disturbances
//   0); the covariance through F = e^(A dt), A the rate's Jacobian at the
//   estimate: exact where A is nilpotent (the series ends: chains of
//   integrators, the bearings' position-velocity-flux chains); where the
//   rate is linear in the state (A constant), the series to the order whose
//   remainder is below double's rounding for dt up to the key `period`, and
//   the state's prediction the exact one of the linear rate with u held,
//   x + (sum_k A^k dt^(k+1)/(k+1)!) rate(x, u), instead of Heun's; else F to
//   second order; Qd = integral_0^dt F(t) Q F(t)^T dt of the same series (Q
//   the spec's spectral densities `q`).
// - Correction: one measurement at a time (R diagonal, the spec's `r`: no
//   matrix inverse), linearised at the prediction, the covariance in Joseph's
//   form (I - K H) P (I - K H)^T + r K K^T, which keeps P positive
//   semidefinite whatever the rounding of K; only the upper triangle is kept,
//   so P is symmetric by construction.
// - Scaling: the filter runs in x = D xi, D = diag(sqrt(p0)), so that its
//   covariance starts at the identity: the bearings' states differ by ten
//   orders of magnitude in SI units, which float could not hold in one matrix.
// - Known relations: a measurement y = a(z) x_k + b(z) affine in a state x_k,
//   with a != 0 at the operating point and z the other states (a coil's
//   current y = c (s0 - x1) x3: the flux from the gap and the current),
//   determines x_k once the others are estimated. After the correction x_k is
//   set to (y - b(z))/a(z) and its covariance to that of the relation
//   (d psi/dz P d psi/dz^T + (d psi/dy)^2 r), so the observer never carries
//   an estimate of what the measurement determines. The prediction still
//   integrates x_k's rate with the known voltage, which is what the
//   correction of z learns from.
#include "synthesis/observer_methods.hpp"

#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

#include <cmath>
#include <set>

namespace ctrlgen {

using namespace GiNaC;

namespace {

using Vector = std::vector<ex>;
using Square = std::vector<std::vector<ex>>;

// The longest period the filter is run at, unless the spec says (key
// `period`): 20 kHz, the bearings' control rate.
constexpr double kDefaultObserverPeriod = 5e-5;

// The filter under construction: its signals in order, a signal only for an
// expression that is not a number or a symbol (structural zeros vanish).
struct Filter {
    const Model& model;
    Observer& observer;
    std::set<std::string> taken;  // every name of the model and of the filter
    size_t n = 0;
    std::vector<ex> scale;        // D: sqrt(p0), exact
    Vector estimate;              // x^ (the Memory's states)
    Square covariance;            // P~, symmetric: [i][j] and [j][i] the one symbol

    std::string unique(const std::string& base) {
        std::string name = base;
        while (!taken.insert(name).second) name += "_";
        return name;
    }
    ex signal(const std::string& name, const ex& e, const std::string& doc = "") {
        if (is_a<numeric>(e) || is_a<symbol>(e)) return e;
        Signal s;
        s.name = unique(name);
        s.symbol = realsymbol(s.name);
        s.expr = e;
        s.doc = doc;
        s.in_output = false;
        observer.signals.push_back(s);
        return s.symbol;
    }
    const std::string& state_name(size_t i) const { return model.states[i].name; }
    lst at(const Vector& x) const {
        lst s;
        for (size_t i = 0; i < n; ++i) s.append(model.states[i].symbol == x[i]);
        for (const Variable& d : model.disturbances) s.append(d.symbol == 0);
        return s;
    }
};

std::set<std::string> model_names(const Model& model) {
    std::set<std::string> names;
    for (const State& s : model.states) names.insert(s.name);
    for (const Variable& v : model.inputs) names.insert(v.name);
    for (const Variable& v : model.disturbances) names.insert(v.name);
    for (const Parameter& p : model.parameters) names.insert(p.name);
    for (const Definition& d : model.definitions) names.insert(d.name);
    for (const Output& y : model.outputs) names.insert(y.name);
    return names;
}

// A relation x_k = psi(z, y): which state a measurement determines.
struct Relation {
    size_t state = 0;
    size_t measurement = 0;  // index into Observer::measured
    ex psi;                  // in the model's state symbols and the measurement's symbol
};

double value_at_operating_point(const Model& model, const ex& e) {
    lst point = model.parameter_values();
    std::vector<double> x(model.states.size(), 0.0);
    for (const auto& [i, v] : model.operating_point.states) x[i] = v;
    for (size_t i = 0; i < x.size(); ++i) point.append(model.states[i].symbol == x[i]);
    for (const auto& [i, v] : model.operating_point.inputs) point.append(model.inputs[i].symbol == v);
    const ex value = evalf(e.subs(point));
    return is_a<numeric>(value) && ex_to<numeric>(value).is_real() ? ex_to<numeric>(value).to_double() : 0.0;
}

bool reads(const ex& e, const Model& model, const std::vector<Relation>& relations) {
    for (const Relation& r : relations)
        if (e.has(model.states[r.state].symbol)) return true;
    return false;
}

// For each measurement in order, the first state (model order) it is affine
// in with a coefficient that is not 0 at the operating point and in which
// neither part reads a state determined before.
std::vector<Relation> known_relations(const Model& model, const Observer& o) {
    std::vector<Relation> relations;
    for (size_t j = 0; j < o.measured.size(); ++j) {
        const ex h = model.outputs[o.measured[j]].expr;
        for (size_t k = 0; k < model.states.size(); ++k) {
            const realsymbol& xk = model.states[k].symbol;
            bool taken = false;
            for (const Relation& r : relations) taken = taken || r.state == k;
            if (taken || !h.has(xk)) continue;
            const ex a = h.diff(xk);
            if (!vanishes(a.diff(xk))) continue;
            const ex b = h.subs(xk == 0);
            if (reads(a, model, relations) || reads(b, model, relations) || a.has(xk)) continue;
            if (value_at_operating_point(model, a) == 0.0) continue;
            relations.push_back({k, j, (o.measurement_symbols[j] - b) / a});
            break;
        }
    }
    return relations;
}

Square symmetric_symbols(Filter& f, const std::vector<double>& initial_diagonal) {
    Square P(f.n, Vector(f.n));
    for (size_t i = 0; i < f.n; ++i)
        for (size_t j = i; j < f.n; ++j) {
            ObserverState s;
            s.name = f.unique("P_" + f.state_name(i) + "_" + f.state_name(j));
            s.symbol = realsymbol(s.name);
            s.initial = i == j ? initial_diagonal[i] : 0.0;
            s.doc = i == j ? "covariance of " + f.state_name(i) + ", scaled by 1/p0" : "covariance of " + f.state_name(i) +
                                                                                            " and " + f.state_name(j) + ", scaled";
            f.observer.states.push_back(s);
            P[i][j] = P[j][i] = s.symbol;
        }
    return P;
}

Square product(const Square& a, const Square& b) {
    const size_t n = a.size();
    Square c(n, Vector(n, 0));
    for (size_t i = 0; i < n; ++i)
        for (size_t j = 0; j < n; ++j)
            for (size_t k = 0; k < n; ++k)
                if (!a[i][k].is_zero() && !b[k][j].is_zero()) c[i][j] += a[i][k] * b[k][j];
    return c;
}

bool all_zero(const Square& a) {
    for (const Vector& row : a)
        for (const ex& e : row)
            if (!vanishes(e)) return false;
    return true;
}

// Heun's step of the rate from the estimate with u held: the prediction x-.
Vector predicted_state(Filter& f) {
    Vector k1(f.n), middle(f.n), prediction(f.n);
    const ex dt = f.observer.dt;
    for (size_t i = 0; i < f.n; ++i) k1[i] = f.signal("k1_" + f.state_name(i), f.model.rate(i, 0).subs(f.at(f.estimate)));
    for (size_t i = 0; i < f.n; ++i) middle[i] = f.signal("xm_" + f.state_name(i), f.estimate[i] + dt * k1[i]);
    const ex half_step = f.signal("half_dt", dt / 2, "dt/2");  // of dt alone: prepare() computes it
    for (size_t i = 0; i < f.n; ++i) {
        const ex k2 = f.signal("k2_" + f.state_name(i), f.model.rate(i, 0).subs(f.at(middle)));
        prediction[i] = f.signal("xp_" + f.state_name(i), f.estimate[i] + half_step * (k1[i] + k2),
                                 "predicted " + f.state_name(i) + " (Heun, u held)");
    }
    return prediction;
}

// The series of e^(A~ t) the filter keeps, and how far: to its end where A~
// is nilpotent; to `order` where the rate is linear in the state; else the
// second order.
struct Transition {
    enum class Kind { nilpotent, linear, second_order };
    std::vector<Square> terms;  // T_k = A~^k / k!
    Kind kind = Kind::second_order;
    size_t order = 2;
    bool exact() const { return kind != Kind::second_order; }
};

// A~ = D^-1 A D at the estimate, its entries signals; the terms of the series
// of e^(A~ t): A~^k / k!, as many as A~ is nilpotent, else up to
// `linear_order` (a linear rate) or the second.
Transition transition_series(Filter& f, std::optional<size_t> linear_order) {
    matrix rates(static_cast<unsigned>(f.n), 1);
    for (size_t i = 0; i < f.n; ++i) rates(static_cast<unsigned>(i), 0) = f.model.rate(i, 0);
    const matrix A = jacobian(rates, f.model.state_symbols());
    Square scaled(f.n, Vector(f.n));
    for (size_t i = 0; i < f.n; ++i)
        for (size_t j = 0; j < f.n; ++j) {
            const ex a = A(static_cast<unsigned>(i), static_cast<unsigned>(j)).subs(f.at(f.estimate)) * f.scale[j] / f.scale[i];
            scaled[i][j] = f.signal("A_" + f.state_name(i) + "_" + f.state_name(j), a);
        }
    Square identity(f.n, Vector(f.n, 0));
    for (size_t i = 0; i < f.n; ++i) identity[i][i] = 1;
    Transition t;
    t.terms = {identity};
    t.kind = linear_order ? Transition::Kind::linear : Transition::Kind::second_order;
    t.order = linear_order.value_or(2);
    // Nilpotency is looked for up to A~^max(n, order) (for a nonlinear rate: A~^3 at most).
    for (size_t k = 1; k <= std::max(f.n, t.order); ++k) {
        Square next = product(t.terms.back(), scaled);
        for (Vector& row : next)
            for (ex& e : row) e = e / static_cast<long>(k);
        if (all_zero(next)) {
            t.kind = Transition::Kind::nilpotent;
            break;
        }
        if (k > t.order) break;  // not nilpotent within the order kept
        t.terms.push_back(next);
    }
    t.order = t.terms.size() - 1;
    return t;
}

// Whether the rate is linear in the state with u held (disturbances 0): its
// Jacobian reads no state and no input.
bool linear_rate(const Model& model) {
    matrix rates(static_cast<unsigned>(model.states.size()), 1);
    for (size_t i = 0; i < model.states.size(); ++i) rates(static_cast<unsigned>(i), 0) = model.rate(i, 0);
    lst no_disturbance;
    for (const Variable& d : model.disturbances) no_disturbance.append(d.symbol == 0);
    const matrix A = jacobian(rates, model.state_symbols());
    for (size_t i = 0; i < A.nops(); ++i) {
        const ex a = A.op(i).subs(no_disturbance);
        for (const State& s : model.states)
            if (a.has(s.symbol)) return false;
        for (const Variable& u : model.inputs)
            if (a.has(u.symbol)) return false;
    }
    return true;
}

// The exact prediction of a linear rate with u held over dt: x- = x^ + G
// rate(x^, u), G = sum_k A^k dt^(k+1)/(k+1)! = D (sum_k T_k dt^(k+1)/(k+1)) D^-1
// (to the series' order, as F).
Vector linear_prediction(Filter& f, const std::vector<Square>& terms) {
    const ex dt = f.observer.dt;
    Vector rate(f.n), prediction(f.n);
    for (size_t i = 0; i < f.n; ++i) rate[i] = f.signal("k1_" + f.state_name(i), f.model.rate(i, 0).subs(f.at(f.estimate)));
    for (size_t i = 0; i < f.n; ++i) {
        ex e = f.estimate[i];
        for (size_t j = 0; j < f.n; ++j) {
            ex g = 0;
            for (size_t k = 0; k < terms.size(); ++k) g += terms[k][i][j] * pow(dt, static_cast<int>(k + 1)) / static_cast<long>(k + 1);
            if (!g.is_zero()) e += f.scale[i] / f.scale[j] * g * rate[j];
        }
        prediction[i] = f.signal("xp_" + f.state_name(i), e, "predicted " + f.state_name(i) + " (exact for the linear rate, u held)");
    }
    return prediction;
}

// F = sum_k T_k dt^k and Qd = sum_kl T_k Q T_l^T dt^(k+l+1)/(k+l+1): the
// covariance's prediction P- = F P F^T + Qd, its upper triangle. Every term
// of Qd is kept, of the series as it is: where a state has no noise of its own
// (q = 0 for a position), its variance grows only through the dt^3 term of
// the velocity's, which a truncation to dt^2 would drop (the self-sensing
// filter's settling went from 0.45 s to 1.75 s without it).
// Noise k's part of Qd_ij, over q_k: sum_ab T_a[i][k] T_b[j][k] dt^(a+b+1)/(a+b+1). Every term where the
// series is exact; else the two lowest orders in dt that are there, which is the second order F keeps (the
// leading term may be of dt^3 or dt^5: a position without noise of its own gets its variance from the
// velocity's or the flux's through the chain).
ex noise_terms(const Transition& t, const ex& dt, size_t i, size_t j, size_t k) {
    const std::vector<Square>& series = t.terms;
    size_t lowest = 2 * series.size();
    for (size_t a = 0; a < series.size(); ++a)
        for (size_t b = 0; b < series.size(); ++b)
            if (!(series[a][i][k] * series[b][j][k]).is_zero()) lowest = std::min(lowest, a + b);
    ex sum = 0;
    for (size_t a = 0; a < series.size(); ++a)
        for (size_t b = 0; b < series.size(); ++b) {
            const ex term = series[a][i][k] * series[b][j][k];
            const size_t kept = t.kind == Transition::Kind::nilpotent ? a + b
                              : t.kind == Transition::Kind::linear ? t.order : lowest + 1;
            if (term.is_zero() || a + b > kept) continue;
            sum += term * pow(dt, static_cast<int>(a + b + 1)) / static_cast<long>(a + b + 1);
        }
    return sum;
}

Square predicted_covariance(Filter& f, const Transition& t, const std::vector<ex>& q) {
    const ex dt = f.observer.dt;
    const std::vector<Square>& series = t.terms;
    Square F(f.n, Vector(f.n, 0));
    for (size_t k = 0; k < series.size(); ++k)
        for (size_t i = 0; i < f.n; ++i)
            for (size_t j = 0; j < f.n; ++j) F[i][j] += series[k][i][j] * pow(dt, static_cast<int>(k));
    for (size_t i = 0; i < f.n; ++i)
        for (size_t j = 0; j < f.n; ++j) F[i][j] = f.signal("F_" + f.state_name(i) + "_" + f.state_name(j), F[i][j]);
    Square FP = product(F, f.covariance);
    for (size_t i = 0; i < f.n; ++i)
        for (size_t j = 0; j < f.n; ++j) FP[i][j] = f.signal("FP_" + f.state_name(i) + "_" + f.state_name(j), FP[i][j]);
    Square predicted(f.n, Vector(f.n, 0));
    for (size_t i = 0; i < f.n; ++i)
        for (size_t j = i; j < f.n; ++j) {
            ex e = 0;
            for (size_t k = 0; k < f.n; ++k) e += FP[i][k] * F[j][k];
            for (size_t k = 0; k < f.n; ++k) e += noise_terms(t, dt, i, j, k) * q[k];
            predicted[i][j] = predicted[j][i] =
                f.signal("Pp_" + f.state_name(i) + "_" + f.state_name(j), e);
        }
    return predicted;
}

// One scalar measurement's correction of x and P~ (Joseph's form), the
// measurement linearised at the prediction.
void correct(Filter& f, size_t j, const Vector& prediction, Vector& x, Square& P, const ex& r) {
    const Output& output = f.model.outputs[f.observer.measured[j]];
    const lst at = f.at(prediction);
    const std::string& m = output.name;
    Vector H(f.n);
    ex residual = f.observer.measurement_symbols[j] - output.expr.subs(at);
    // H~ = H D, the scaled row, named: the gain and Joseph's products read it (one product a use saved).
    for (size_t k = 0; k < f.n; ++k) {
        H[k] = f.signal("H_" + m + "_" + f.state_name(k), output.expr.diff(f.model.states[k].symbol).subs(at) * f.scale[k]);
        if (!(x[k] - prediction[k]).is_zero()) residual -= H[k] / f.scale[k] * (x[k] - prediction[k]);
    }
    const ex innovation = f.signal("innovation_" + m, residual, "measured minus predicted " + m);
    f.observer.innovation.push_back(innovation);
    Vector PH(f.n, 0), K(f.n);
    ex s = r;
    for (size_t i = 0; i < f.n; ++i) {
        for (size_t k = 0; k < f.n; ++k) PH[i] += P[i][k] * H[k];
        PH[i] = f.signal("PH_" + m + "_" + f.state_name(i), PH[i]);
        s += H[i] * PH[i];
    }
    s = f.signal("S_" + m, s, "innovation variance of " + m);
    for (size_t i = 0; i < f.n; ++i) K[i] = f.signal("K_" + m + "_" + f.state_name(i), PH[i] / s);
    for (size_t i = 0; i < f.n; ++i) x[i] = f.signal("xc_" + m + "_" + f.state_name(i), x[i] + f.scale[i] * K[i] * innovation);
    Square M(f.n, Vector(f.n));
    for (size_t i = 0; i < f.n; ++i)
        for (size_t l = 0; l < f.n; ++l) M[i][l] = f.signal("M_" + m + "_" + f.state_name(i) + "_" + f.state_name(l), P[i][l] - K[i] * PH[l]);
    Vector MH(f.n, 0);
    for (size_t i = 0; i < f.n; ++i) {
        for (size_t l = 0; l < f.n; ++l) MH[i] += M[i][l] * H[l];
        MH[i] = f.signal("MH_" + m + "_" + f.state_name(i), MH[i]);
    }
    for (size_t i = 0; i < f.n; ++i)
        for (size_t l = i; l < f.n; ++l)
            P[i][l] = P[l][i] = f.signal("Pc_" + m + "_" + f.state_name(i) + "_" + f.state_name(l),
                                         M[i][l] - MH[i] * K[l] + r * K[i] * K[l]);
}

// The determined states set from their relations at the corrected estimate,
// with the covariance of the relation (scaled): e = psi(z, y),
// d xi_e = g . d xi_z + g_y d y.
void apply_relations(Filter& f, const std::vector<Relation>& relations, Vector& x, Square& P, const std::vector<ex>& r) {
    std::vector<bool> determined(f.n, false);
    for (const Relation& rel : relations) determined[rel.state] = true;
    const lst at = f.at(x);
    std::vector<Vector> g(relations.size(), Vector(f.n, 0));
    std::vector<ex> gy(relations.size());
    for (size_t a = 0; a < relations.size(); ++a) {
        const Relation& rel = relations[a];
        for (size_t k = 0; k < f.n; ++k)
            if (!determined[k] && rel.psi.has(f.model.states[k].symbol))
                g[a][k] = f.signal("G_" + f.state_name(rel.state) + "_" + f.state_name(k),
                                   rel.psi.diff(f.model.states[k].symbol).subs(at) * f.scale[k] / f.scale[rel.state]);
        gy[a] = f.signal("Gy_" + f.state_name(rel.state), rel.psi.diff(f.observer.measurement_symbols[rel.measurement]).subs(at) /
                                                              f.scale[rel.state]);
    }
    Square next = P;
    for (size_t a = 0; a < relations.size(); ++a) {
        const size_t e = relations[a].state;
        for (size_t w = 0; w < f.n; ++w) {
            if (determined[w]) continue;
            ex sum = 0;
            for (size_t z = 0; z < f.n; ++z) sum += g[a][z] * P[z][w];
            next[e][w] = next[w][e] = f.signal("Pr_" + f.state_name(std::min(e, w)) + "_" + f.state_name(std::max(e, w)), sum);
        }
        for (size_t b = a; b < relations.size(); ++b) {
            const size_t e2 = relations[b].state;
            ex sum = a == b ? gy[a] * gy[a] * r[relations[a].measurement] : ex(0);
            for (size_t z = 0; z < f.n; ++z)
                for (size_t w = 0; w < f.n; ++w) sum += g[a][z] * g[b][w] * P[z][w];
            next[e][e2] = next[e2][e] = f.signal("Pr_" + f.state_name(std::min(e, e2)) + "_" + f.state_name(std::max(e, e2)), sum);
        }
    }
    for (const Relation& rel : relations)
        x[rel.state] = f.signal("xr_" + f.state_name(rel.state), rel.psi.subs(at),
                                f.state_name(rel.state) + " as the measurement determines it");
    P = next;
}

// sqrt(p0): exact where the spec's decimal is a rational square (1e-8 -> 1/10^4), so that the
// scaled coefficients read as the spec's numbers; else the double's square root.
ex scale_of(double p0) {
    const numeric exact = exact_decimal(p0);
    const ex root = sqrt(exact);
    if (is_a<numeric>(root) && ex_to<numeric>(root).is_rational()) return root;
    return numeric_of(std::sqrt(p0));
}

ex gain(Filter& f, const std::string& name, double value, const std::string& doc) {
    LawParameter parameter;
    parameter.name = f.unique(name);
    parameter.symbol = realsymbol(parameter.name);
    parameter.value = value;
    parameter.doc = doc;
    f.observer.parameters.push_back(parameter);
    return parameter.symbol;
}

void report(Observer& o, const Model& model, const std::vector<Relation>& relations, const Transition& t, double period) {
    std::string text = fmt::format("Discrete extended Kalman filter on the {} states from the measurements (", model.states.size());
    for (size_t j = 0; j < o.measured.size(); ++j) text += (j ? ", " : "") + model.outputs[o.measured[j]].name;
    text += "), one at a time, the covariance in Joseph's form, scaled by D = diag(sqrt(p0)). ";
    if (t.kind == Transition::Kind::nilpotent)
        text += "The rate's Jacobian is nilpotent: F = e^(A dt) and Qd are exact.";
    else if (t.kind == Transition::Kind::linear)
        text += fmt::format("The rate is linear in the state: the prediction is the exact one with u held, and F = e^(A dt) and "
                            "Qd are the series to order {}, whose remainder is below double's rounding for dt up to {:g} s "
                            "(the key `period`).",
                            t.order, period);
    else
        text += "F = e^(A dt) and Qd are kept to second order in dt (the Jacobian is not nilpotent).";
    o.report.push_back({text, {}});
    for (const Relation& rel : relations)
        o.report.push_back({"Known relation: the measurement " + model.outputs[o.measured[rel.measurement]].name + " determines " +
                                model.states[rel.state].name + " given the other states; after each correction the filter sets it to " +
                                "its value and its covariance to the relation's, and does not estimate it.",
                            {{model.states[rel.state].name, rel.psi}}});
}

Observer ekf_filter(const Model& model, Observer o, const std::vector<double>& q, const std::vector<double>& r,
                    const std::vector<double>& p0, const std::vector<double>& initial, bool use_relations,
                    std::optional<size_t> linear_order, double period) {
    Filter f{model, o, model_names(model), model.states.size(), {}, {}, {}};
    f.taken.insert("dt");
    for (const realsymbol& y : o.measurement_symbols) f.taken.insert(y.get_name());
    for (size_t i = 0; i < f.n; ++i) {
        f.scale.push_back(scale_of(p0[i]));
        ObserverState s;
        s.name = f.unique(f.state_name(i) + "_hat");
        s.symbol = realsymbol(s.name);
        s.initial = initial[i];
        s.doc = "estimate of " + f.state_name(i) + (model.states[i].doc.empty() ? "" : " (" + model.states[i].doc + ")");
        s.unit = model.states[i].unit;
        o.states.push_back(s);
        f.estimate.push_back(s.symbol);
    }
    f.covariance = symmetric_symbols(f, std::vector<double>(f.n, 1.0));
    std::vector<ex> q_scaled, r_symbols;
    for (size_t i = 0; i < f.n; ++i)
        q_scaled.push_back(gain(f, "q_" + f.state_name(i), q[i], "process noise density of " + f.state_name(i) + " (its rate's, per s)") /
                           (f.scale[i] * f.scale[i]));
    for (size_t j = 0; j < o.measured.size(); ++j)
        r_symbols.push_back(gain(f, "r_" + model.outputs[o.measured[j]].name, r[j], "noise variance of " + model.outputs[o.measured[j]].name));
    const std::vector<Relation> relations = use_relations ? known_relations(model, o) : std::vector<Relation>{};
    // A nonlinear rate: Heun's prediction, then the series at the estimate; a
    // linear one: the series first, its prediction the series' own.
    Vector prediction;
    if (!linear_order) prediction = predicted_state(f);
    const Transition transition = transition_series(f, linear_order);
    if (linear_order) prediction = linear_prediction(f, transition.terms);
    // The series' terms read A~ at the estimate: F, Qd follow from them.
    Square P = predicted_covariance(f, transition, q_scaled);
    Vector x = prediction;
    for (size_t j = 0; j < o.measured.size(); ++j) correct(f, j, prediction, x, P, r_symbols[j]);
    apply_relations(f, relations, x, P, r_symbols);
    const size_t estimates = f.n;
    for (size_t i = 0; i < estimates; ++i) o.states[i].next = x[i];
    size_t k = estimates;
    for (size_t i = 0; i < f.n; ++i)
        for (size_t j = i; j < f.n; ++j) o.states[k++].next = P[i][j];
    for (size_t i = 0; i < f.n; ++i) o.estimate[i] = x[i];
    for (const Relation& rel : relations) {
        o.determined_by[rel.state] = model.states[rel.state].name + " = " + to_text(rel.psi);
    }
    report(o, model, relations, transition, period);
    o.doc = "extended Kalman filter";
    return o;
}

// The order N of the series of e^(A~ dt) for a linear rate: the least
// N >= 2 whose remainder, h^(N+1)/(N+1)! e^h with h = |A~|_inf dt at the spec's
// parameter values, is below double's unit roundoff 2^-53 for dt up to
// `period`; nullopt where the rate is not linear. Refused beyond 12 terms.
std::optional<size_t> linear_series_order(const Model& model, const std::vector<double>& p0, double period,
                                          const ControllerKeys& keys) {
    if (!linear_rate(model)) return std::nullopt;
    const size_t n = model.states.size();
    double norm = 0;
    for (size_t i = 0; i < n; ++i) {
        double row = 0;
        for (size_t j = 0; j < n; ++j) {
            const ex a = evalf((model.rate(i, 0).diff(model.states[j].symbol) * scale_of(p0[j]) / scale_of(p0[i]))
                                   .subs(model.parameter_values()));
            if (!is_a<numeric>(a)) return std::nullopt;  // not a number at the parameters' values: kept to second order
            row += std::abs(ex_to<numeric>(a).to_double());
        }
        norm = std::max(norm, row);
    }
    const double h = norm * period;
    double remainder = h * std::exp(h);  // h^(N+1)/(N+1)! e^h, from N = 0
    for (size_t order = 1; order <= 12; ++order) {
        remainder *= h / static_cast<double>(order + 1);
        if (order >= 2 && remainder < std::ldexp(1.0, -53)) return order;
    }
    const std::string what =
        fmt::format("the rate is linear, |A| period = {:g}: the series of e^(A dt) would need more than 12 terms to be "
                          "exact at this period; give a shorter `period` (the longest dt update() is called with)",
                          h);
    if (keys.get("period")) keys.fail(*keys.get("period"), "period", what);
    keys.fail("key `period` absent (" + fmt::format("{:g}", period) + " s): " + what);
}

}  // namespace

Observer ekf_observer(const Model& model, const ControllerRequest& request) {
    const ControllerKeys keys(model, request, {"measurements", "q", "r", "p0", "initial", "known_relations", "period"}, "[[observer]]");
    Observer o = start_observer(model, request, keys);
    std::vector<std::string> states, measurements;
    for (const State& s : model.states) states.push_back(s.name);
    for (size_t m : o.measured) measurements.push_back(model.outputs[m].name);
    const std::vector<double> q = numbers_per(keys, "q", states, std::nullopt, false);
    for (size_t i = 0; i < q.size(); ++i)
        if (!(q[i] >= 0)) keys.fail(keys.get("q")->items[i], "q", "the entry for `" + states[i] + "` must be >= 0");
    const std::vector<double> r = numbers_per(keys, "r", measurements, std::nullopt, true);
    const std::vector<double> p0 = numbers_per(keys, "p0", states, std::nullopt, true);
    std::vector<double> initial(model.states.size(), 0.0);
    for (const auto& [i, v] : model.operating_point.states) initial[i] = v;
    if (keys.get("initial")) initial = numbers_per(keys, "initial", states, std::nullopt, false);
    const bool use_relations = !keys.get("known_relations") || keys.boolean(*keys.get("known_relations"), "known_relations");
    const double period = keys.get("period") ? keys.number(*keys.get("period"), "period") : kDefaultObserverPeriod;
    if (!(period > 0)) keys.fail(*keys.get("period"), "period", "must be a positive number of seconds");
    return ekf_filter(model, std::move(o), q, r, p0, initial, use_relations, linear_series_order(model, p0, period, keys), period);
}

}  // namespace ctrlgen
