// check_loop(): the equilibrium the closed loop holds, the loop's pieces
// linearised there, and what the composed loop's eigenvalues, margins and
// sensitivity peaks are; loop_lines() says it.
#include "check/loop.hpp"

#include "analysis/equilibrium.hpp"
#include "analysis/linearization.hpp"
#include "lower/lower.hpp"
#include "symbolic/zero_test.hpp"
#include "synthesis/linear_design.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>

namespace ctrlgen::check {

using Eigen::MatrixXd;
using Index = Eigen::Index;

namespace {

// The unknowns (x, z) of the fixed point, each with a scale the steps of the
// differences are taken relative to: its value, the half-width of a state's
// range, or 1e-3 (a gap of a bearing, a flux, at 0).
std::vector<double> scales(const Model& model, const std::vector<double>& values, size_t states) {
    std::vector<double> out;
    for (size_t i = 0; i < values.size(); ++i) {
        double s = std::max(std::abs(values[i]), 1e-3);
        if (i < states && model.states[i].range) s = std::max(std::abs(values[i]), (model.states[i].range->second - model.states[i].range->first) / 2);
        out.push_back(s > 0 && std::isfinite(s) ? s : 1e-3);
    }
    return out;
}

bool finite(const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double a) { return std::isfinite(a); });
}

// The fixed point's residual at (x, z): the plant's rate with u = step()'s
// and the law's states' change per second; the mode step() was in.
struct Residual {
    Eigen::VectorXd F;
    std::string mode;
};
Residual residual(const FirmwareLoop& law, const std::vector<double>& xz, size_t n) {
    const std::vector<double> x(xz.begin(), xz.begin() + static_cast<long>(n)), z(xz.begin() + static_cast<long>(n), xz.end());
    const FirmwareLaw::Step s = law.step(law.measured(x), z);
    std::vector<double> F = law.rate(x, s.u);
    for (size_t i = 0; i < z.size(); ++i) F.push_back((s.z[i] - z[i]) / law.period());
    Residual r{Eigen::Map<const Eigen::VectorXd>(F.data(), static_cast<Index>(F.size())), s.mode};
    if (!finite(F)) r.F.setConstant(INFINITY);
    return r;
}

// Newton's method on the residual from the start, each step the least-change
// solution (a law's estimate that any value holds leaves a direction free),
// halved until the scaled residual falls. True when every row of the
// residual is within 1e-9 of what its terms move it by.
// `first`: the unknowns and rows from which on (0: all; n: the law's states
// alone, the plant held: their own fixed point, a filter at its input, before
// the whole loop's).
bool newton(FirmwareLoop& law, std::vector<double>& xz, size_t n, const std::vector<double>& scale, size_t first, std::string& why) {
    const size_t N = xz.size();
    const auto rows = [&](const Residual& r) { return Eigen::VectorXd(r.F.tail(r.F.size() - static_cast<Index>(first))); };
    for (int iteration = 0; iteration < 60; ++iteration) {
        const std::vector<double> x(xz.begin(), xz.begin() + static_cast<long>(n)), z(xz.begin() + static_cast<long>(n), xz.end());
        law.hold_memory(law.measured(x), z);
        const Eigen::VectorXd F = rows(residual(law, xz, n));
        if (!F.allFinite()) return why = "the loop is not finite there (mode `" + residual(law, xz, n).mode + "`)", false;
        MatrixXd J(F.size(), static_cast<Index>(N - first));
        for (size_t j = first; j < N; ++j) {
            std::vector<double> plus = xz, minus = xz;
            plus[j] += 1e-7 * scale[j], minus[j] -= 1e-7 * scale[j];
            J.col(static_cast<Index>(j - first)) = (rows(residual(law, plus, n)) - rows(residual(law, minus, n))) / (2e-7 * scale[j]);
        }
        Eigen::VectorXd size = Eigen::VectorXd::Constant(F.size(), 1e-300);
        for (size_t j = first; j < N; ++j) size += J.col(static_cast<Index>(j - first)).cwiseAbs() * scale[j];
        const auto merit = [&](const Eigen::VectorXd& G) { return G.size() ? G.cwiseQuotient(size).cwiseAbs().maxCoeff() : 0.0; };
        if (!J.allFinite()) return why = "the loop's Jacobian is not finite there", false;
        if (merit(F) <= 1e-9) return true;
        const Eigen::VectorXd step = J.completeOrthogonalDecomposition().solve(-F);
        double t = 1;
        for (int halving = 0; halving < 30; ++halving, t /= 2) {
            std::vector<double> next = xz;
            for (size_t j = first; j < N; ++j) next[j] += t * step(static_cast<Index>(j - first));
            const Eigen::VectorXd rn = rows(residual(law, next, n));
            if (rn.allFinite() && merit(rn) < merit(F)) {
                xz = next;
                break;
            }
        }
        if (t < 1e-9) return why = fmt::format("Newton's method stalls (scaled residual {:.3g})", merit(F)), false;
    }
    return why = "Newton's method does not converge in 60 steps", false;
}

// The start: the spec's [operating_point] completed by the equilibrium
// search (as the linear designs start), the law's states at their initial
// values; a tracking law's reference at its outputs' values there, an input
// no law drives at the search's value.
std::vector<double> start(const Model& model, FirmwareLoop& loop) {
    std::vector<GiNaC::ex> held;
    std::vector<double> values;
    for (const auto& [i, v] : model.operating_point.states) held.push_back(model.states[i].symbol), values.push_back(v);
    const Equilibrium e = find_equilibrium(model, held, values, false);
    std::vector<double> x(model.states.size(), 0.0), u(model.inputs.size(), 0.0);
    if (e.found) x = e.x, u = e.u;
    else
        for (const auto& [i, v] : model.operating_point.states) x[i] = v;
    loop.hold_inputs_at(u);
    loop.track_outputs_at(x);
    std::vector<double> xz = x;
    for (double z : loop.initial_states()) xz.push_back(z);
    return xz;
}

// d f / d v at v by differences, per variable at the step (10^-3 ..
// 10^-11 of its scale) where two successive estimates agree best, every
// evaluation in the mode `mode` f has at v. Central where both sides stay in
// the mode, and then the one-sided slopes must agree (a corner, |s| or
// sign(s) of an s that vanishes there, is not differentiable); one-sided,
// second order, where only one side does (the equilibrium on a switching
// surface: the mode active there linearised, said in `notes`). Empty, and
// why, where no step stays in the mode.
struct Evaluation {
    std::vector<double> values;
    std::string mode;
};
using Evaluated = std::function<Evaluation(const std::vector<double>&)>;

// The estimates of column j at the steps that stay in the mode; `sided`: +1
// or -1 where they are one-sided, 0 where central; `kink`: the one-sided
// slopes' difference, per central estimate.
struct Column {
    std::vector<Eigen::VectorXd> estimates, kink;
    std::vector<double> spread;  // per estimate: |f(v + h) - f(v - h)| (one-sided: |f(v + 2h) - f(v)|), largest step first
    int sided = 0;
    std::string other;  // a mode met beside it
};
Column column(const Evaluated& f, const std::vector<double>& v, const Evaluation& at, size_t j, double scale) {
    const Index rows = static_cast<Index>(at.values.size());
    const auto moved = [&](double h) {
        std::vector<double> w = v;
        w[j] += h;
        return f(w);
    };
    const auto vector_of = [&](const Evaluation& e) { return Eigen::Map<const Eigen::VectorXd>(e.values.data(), rows); };
    const auto same = [&](const Evaluation& e) { return e.mode == at.mode && finite(e.values); };
    Column c;
    const Eigen::VectorXd f0 = vector_of(at);
    for (const int wanted : {0, 1, -1}) {  // central first, then either side
        for (int k = 3; k <= 11; ++k) {
            const double h = std::pow(10.0, -k) * scale;
            const Evaluation p = moved(wanted == 0 ? h : wanted * h), m = moved(wanted == 0 ? -h : 2 * wanted * h);
            if (!same(p) || !same(m)) {
                c.other = !same(p) ? p.mode : m.mode;
                continue;
            }
            c.spread.push_back((vector_of(p) - vector_of(m)).lpNorm<Eigen::Infinity>());
            if (wanted == 0) {
                c.estimates.push_back((vector_of(p) - vector_of(m)) / (2 * h));
                c.kink.push_back((vector_of(p) - f0) / h - (f0 - vector_of(m)) / h);
            } else {
                c.estimates.push_back((4 * vector_of(p) - 3 * f0 - vector_of(m)) / (2 * wanted * h));
            }
            // Three steps, the last two agreeing to 1e-9: settled (a hundredfold range of steps for the jump test).
            const size_t e = c.estimates.size();
            if (e >= 3 && (c.estimates[e - 1] - c.estimates[e - 2]).lpNorm<Eigen::Infinity>() <=
                              1e-9 * c.estimates[e - 1].lpNorm<Eigen::Infinity>())
                break;
        }
        if (!c.estimates.empty()) return c.sided = wanted, c;
    }
    return c;
}

std::optional<MatrixXd> differentiate(const Evaluated& f, const std::vector<double>& v, const std::vector<double>& scale,
                                      const std::vector<std::string>& names, std::vector<std::string>& notes, std::string& why) {
    const Evaluation at = f(v);
    MatrixXd D(static_cast<Index>(at.values.size()), static_cast<Index>(v.size()));
    std::vector<std::string> one_sided;
    for (size_t j = 0; j < v.size(); ++j) {
        const Column c = column(f, v, at, j, scale[j]);
        if (c.estimates.empty())
            return why = fmt::format("not differentiable at the equilibrium: {} moved either way by 1e-11 of its scale puts the law "
                                     "in mode `{}` (it is in `{}` there)", names[j], c.other, at.mode),
                   std::nullopt;
        size_t best = c.estimates.size() - 1;
        double agreement = c.estimates.size() == 1 ? 0 : INFINITY;
        for (size_t k = 0; k + 1 < c.estimates.size(); ++k) {
            const double d = (c.estimates[k] - c.estimates[k + 1]).lpNorm<Eigen::Infinity>() /
                             (c.estimates[k].lpNorm<Eigen::Infinity>() + 1e-300);
            if (d < agreement) agreement = d, best = k + 1;
        }
        // A jump (sign(s) at s = 0): the change across the point does not shrink with the step (a continuous
        // law's does, to rounding: 1e-13 of its value).
        const double rounding = 1e-13 * Eigen::Map<const Eigen::VectorXd>(at.values.data(), D.rows()).lpNorm<Eigen::Infinity>();
        if (c.spread.size() > 2 && c.spread.back() > 0.5 * c.spread.front() && c.spread.back() > rounding)
            return why = fmt::format("not differentiable at the equilibrium: the law jumps there in {} (mode `{}`: its change across "
                                     "the point does not shrink with the step)", names[j], at.mode),
                   std::nullopt;
        // A smooth law's one-sided slopes differ by h f'', a corner's by the jump of f' at every step.
        const auto kinked = [&](size_t k) {
            return c.kink[k].lpNorm<Eigen::Infinity>() > 1e-2 * (c.estimates[k].lpNorm<Eigen::Infinity>() + 1e-300);
        };
        if (c.sided == 0 && kinked(best) && kinked(std::min(best + 1, c.estimates.size() - 1)))
            return why = fmt::format("not differentiable at the equilibrium: the law's one-sided derivatives in {} differ (a corner "
                                     "in mode `{}`: a sign or an absolute value of a quantity that vanishes there)", names[j], at.mode),
                   std::nullopt;
        if (c.sided != 0) one_sided.push_back(fmt::format("{} from {} (`{}` {})", names[j], c.sided > 0 ? "above" : "below", c.other,
                                                          c.sided > 0 ? "below" : "above"));
        D.col(static_cast<Index>(j)) = c.estimates[best];
    }
    // What a difference leaves of an exact 0 (a term rounding cancels: 1e-12 of the row's size) is 0: a
    // defective eigenvalue at 1 (a double integrator the law does not move) splits by the root of such noise.
    for (Index i = 0; i < D.rows(); ++i) {
        double row = 0;
        for (Index j = 0; j < D.cols(); ++j) row = std::max(row, std::abs(D(i, j)) * scale[static_cast<size_t>(j)]);
        for (Index j = 0; j < D.cols(); ++j)
            if (std::abs(D(i, j)) * scale[static_cast<size_t>(j)] <= 1e-9 * row) D(i, j) = 0;
    }
    if (!one_sided.empty()) {
        std::string list;
        for (const std::string& s : one_sided) list += (list.empty() ? "" : "; ") + s;
        notes.push_back("the equilibrium is on a switching surface: mode `" + at.mode + "` linearised one-sided in " + list);
    }
    return D;
}

// The laws' step() linearised at (y*, z*): du/dy, du/dz, dz+/dy, dz+/dz.
bool linearise_law(const Model& model, const FirmwareLoop& loop, LoopCheck& out) {
    const std::vector<double> y = loop.measured(out.x);
    std::vector<double> v = y, scale;
    v.insert(v.end(), out.z.begin(), out.z.end());
    for (double value : v) scale.push_back(std::max(std::abs(value), 1e-3));
    const std::vector<double> state_scales = scales(model, out.x, out.x.size());
    const MatrixXd C = loop.measurement_jacobian(out.x);
    for (Index i = 0; i < C.rows(); ++i)  // a measured state's scale is the state's
        for (Index j = 0; j < C.cols(); ++j)
            if (C(i, j) == 1 && C.row(i).cwiseAbs().sum() == 1) scale[static_cast<size_t>(i)] = state_scales[static_cast<size_t>(j)];
    const size_t r = y.size(), m = out.u.size(), q = out.z.size();
    const auto f = [&](const std::vector<double>& at) {
        const FirmwareLaw::Step s = loop.step(std::vector<double>(at.begin(), at.begin() + static_cast<long>(r)),
                                              std::vector<double>(at.begin() + static_cast<long>(r), at.end()));
        Evaluation e{s.u, s.mode};
        e.values.insert(e.values.end(), s.z.begin(), s.z.end());
        return e;
    };
    const std::optional<MatrixXd> D = differentiate(f, v, scale, loop.variable_names(), out.notes, out.why_not);
    if (!D) return false;
    const Index R = static_cast<Index>(r), M = static_cast<Index>(m), Q = static_cast<Index>(q);
    out.loop.Ky = D->block(0, 0, M, R), out.loop.Kz = D->block(0, R, M, Q);
    out.loop.Zy = D->block(M, 0, Q, R), out.loop.Zz = D->block(M, R, Q, Q);
    out.loop.C = C;
    return true;
}

// A law on its estimator's estimate, as two blocks: the law alone at the
// estimate (du/dx^, du/dz, dz+/dx^, dz+/dz) and the observer's update() at
// (w*, y*, u*) (EstimatorBlock: its states' and the law's measurements'
// derivatives in w, y and the input of the period before).
bool linearise_estimated(const Model& model, const FirmwareLoop& loop, LoopCheck& out, const std::vector<double>& applied) {
    const FirmwareLaw& law = *loop.laws()[0];
    const FirmwareObserver& observer = *loop.observer();
    const std::vector<double> y = observer.sensed(out.x);
    const std::vector<double> estimated = law.measured(observer.update(y, applied, out.w).estimate);
    const std::vector<double> state_scales = scales(model, out.x, out.x.size());
    std::vector<double> v = estimated, scale;
    v.insert(v.end(), out.z.begin(), out.z.end());
    for (double value : v) scale.push_back(std::max(std::abs(value), 1e-3));
    std::vector<std::string> names;
    for (const Variable& m : law.law().measurements) names.push_back("the estimate of " + m.name);
    for (const ControllerState& z : law.law().states) names.push_back("the law's state " + z.name);
    const size_t r = estimated.size(), q = out.z.size(), e = out.w.size(), s = y.size(), m = applied.size();
    const auto f = [&](const std::vector<double>& at) {
        const FirmwareLaw::Step st = law.step(std::vector<double>(at.begin(), at.begin() + static_cast<long>(r)),
                                              std::vector<double>(at.begin() + static_cast<long>(r), at.end()));
        Evaluation ev{st.u, st.mode};
        ev.values.insert(ev.values.end(), st.z.begin(), st.z.end());
        return ev;
    };
    const std::optional<MatrixXd> D = differentiate(f, v, scale, names, out.notes, out.why_not);
    if (!D) return false;
    const Index R = static_cast<Index>(r), M = static_cast<Index>(m), Q = static_cast<Index>(q);
    out.loop.Ky = D->block(0, 0, M, R), out.loop.Kz = D->block(0, R, M, Q);
    out.loop.Zy = D->block(M, 0, Q, R), out.loop.Zz = D->block(M, R, Q, Q);
    std::vector<double> w = out.w, wscale;
    w.insert(w.end(), y.begin(), y.end());
    w.insert(w.end(), applied.begin(), applied.end());
    for (double value : w) wscale.push_back(std::max(std::abs(value), 1e-3));
    std::vector<std::string> wnames;
    for (size_t k = 0; k < observer.states(); ++k) wnames.push_back("the observer's state " + observer.state(k).name);
    for (size_t k : observer.observer().measured) wnames.push_back("the sensor " + model.outputs[k].name);
    for (const Variable& u : model.inputs) wnames.push_back("the input " + u.name + " of the period before");
    const auto g = [&](const std::vector<double>& at) {
        const auto cut = [&](size_t from, size_t count) {
            return std::vector<double>(at.begin() + static_cast<long>(from), at.begin() + static_cast<long>(from + count));
        };
        const FirmwareObserver::Update u = observer.update(cut(e, s), cut(e + s, m), cut(0, e));
        Evaluation ev{u.w, u.mode};
        const std::vector<double> read = law.measured(u.estimate);
        ev.values.insert(ev.values.end(), read.begin(), read.end());
        return ev;
    };
    const std::optional<MatrixXd> W = differentiate(g, w, wscale, wnames, out.notes, out.why_not);
    if (!W) return false;
    const Index E = static_cast<Index>(e), S = static_cast<Index>(s);
    out.loop.estimator = EstimatorBlock{observer.sensor_jacobian(out.x), W->block(0, 0, E, E), W->block(0, E, E, S),
                                        W->block(0, E + S, E, M), W->block(E, 0, R, E), W->block(E, E, R, S), W->block(E, E + S, R, M)};
    out.loop.C = MatrixXd::Zero(R, static_cast<Index>(out.x.size()));
    return true;
}

// The plant at (x*, u*), exactly, and its zero-order hold for the period.
void linearise_plant(const Model& model, LoopCheck& out) {
    GiNaC::lst point = model.parameter_values();
    for (size_t i = 0; i < out.x.size(); ++i) point.append(model.states[i].symbol == out.x[i]);
    for (size_t j = 0; j < out.u.size(); ++j) point.append(model.inputs[j].symbol == out.u[j]);
    for (const Variable& d : model.disturbances) point.append(d.symbol == 0);
    const LinearizationExpressions e = linearization_expressions(model, {});
    MatrixXd A(e.A.rows(), e.A.cols()), B(e.B.rows(), e.B.cols());
    for (unsigned i = 0; i < e.A.rows(); ++i)
        for (unsigned j = 0; j < e.A.cols(); ++j) A(i, j) = exact_value_at(e.A(i, j), point);
    for (unsigned i = 0; i < e.B.rows(); ++i)
        for (unsigned j = 0; j < e.B.cols(); ++j) B(i, j) = exact_value_at(e.B(i, j), point);
    out.loop.period = out.period;
    zero_order_hold(A, B, out.period, out.loop.Ad, out.loop.Bd);
}

void analyse(const Model& model, const FirmwareLoop& loop_of, LoopCheck& out) {
    const ComposedLoop loop = compose(out.loop);
    const Eigen::EigenSolver<MatrixXd> solver(loop.A, false);
    for (Index i = 0; i < solver.eigenvalues().size(); ++i) {
        // The differences are good to about 1e-8 (of 1, |z| at most about 1): a part below 1e-7 is theirs, 0,
        // so that the text does not follow the last bits of a difference or a solver.
        std::complex<double> z = solver.eigenvalues()(i);
        if (std::abs(z.imag()) <= 1e-7) z = {z.real(), 0};
        if (std::abs(z.real()) <= 1e-7) z = {0, z.imag()};
        if (std::abs(z - 1.0) <= 1e-12) z = 1;
        out.eigenvalues.push_back(z);
    }
    std::sort(out.eigenvalues.begin(), out.eigenvalues.end(), [](std::complex<double> a, std::complex<double> b) {
        const double ra = round_to_digits(std::abs(a), 10), rb = round_to_digits(std::abs(b), 10);
        return ra != rb ? ra > rb : a.imag() > b.imag();
    });
    const auto within = [&](double bound) {  // every |z| below bound
        return std::all_of(out.eigenvalues.begin(), out.eigenvalues.end(), [&](std::complex<double> z) { return std::abs(z) < bound; });
    };
    out.stable = within(1 - 1e-9);
    // Modes at z = 1 the linearised law does not move (an estimate any value holds, a rotor without force at
    // zero bias: a double integrator) form a defective cluster there, which the differences' errors (1e-9)
    // split by their square root: counted at 1 where A - I has a null space and they are within 1e-4.
    const Eigen::JacobiSVD<MatrixXd> svd(loop.A - MatrixXd::Identity(loop.A.rows(), loop.A.cols()));
    const double tolerance = 1e-7 * std::max(1.0, loop.A.norm());
    out.at_one = 0;
    if (svd.singularValues().size() && svd.singularValues().minCoeff() <= tolerance)
        for (const std::complex<double>& z : out.eigenvalues) out.at_one += std::abs(z - 1.0) <= 1e-4;
    if (out.at_one > 0)  // the cluster at 1, as it is counted
        for (std::complex<double>& z : out.eigenvalues)
            if (std::abs(z - 1.0) <= 1e-4) z = 1;
    out.marginal = !out.stable && std::all_of(out.eigenvalues.begin(), out.eigenvalues.end(), [&](std::complex<double> z) {
        return std::abs(z) < 1 - 1e-9 || std::abs(z) < 1 + 1e-9 || (out.at_one > 0 && std::abs(z - 1.0) <= 1e-4);
    });
    const std::vector<double> grid = frequency_grid(out.eigenvalues, out.period);
    for (size_t j = 0; j < model.inputs.size(); ++j) {
        const auto& held = loop_of.held_inputs();
        if (std::find(held.begin(), held.end(), j) != held.end()) continue;  // no loop through it
        out.margins.push_back(margins(loop, j, out.period, grid));
        out.margins.back().input = model.inputs[j].name;
    }
    out.input_peak = sensitivity_peak(loop, out.period, grid, true);
    out.sensor_peak = sensitivity_peak(loop, out.period, grid, false);
    out.zone = zone_of(out.input_peak.value);
}

std::string equilibrium_of(const Model& model, const FirmwareLoop& loop, const LoopCheck& c) {
    const auto stable_text = [](double v) { return ctrlgen::stable_text(v == 0 ? 0.0 : v); };  // -0 as 0
    std::string s;
    for (size_t i = 0; i < c.x.size(); ++i) s += fmt::format("{}{} = {}", i ? ", " : "", model.states[i].name, stable_text(round_to_digits(c.x[i], 8)));
    for (size_t j = 0; j < c.u.size(); ++j) s += fmt::format("{}{} = {}", j ? ", " : "; ", model.inputs[j].name, stable_text(round_to_digits(c.u[j], 8)));
    size_t k = 0;
    for (const auto& law : loop.laws())
        for (const ControllerState& z : law->law().states) s += fmt::format("{}{} = {}", k ? ", " : "; ", z.name, stable_text(round_to_digits(c.z[k], 8))), ++k;
    return s;
}

// The observer's held states (a covariance) settled at the start: at the
// fixed point of update() at its measurements and inputs there
// (FirmwareObserver::settle(): Newton's method after a hundred periods, at
// most kSettlingPeriods of update() where it finds none); its estimates
// start where that left them. Said in a note when they have not settled (to
// 1e-6 of themselves over the last tenth).
constexpr int kSettlingPeriods = 10000;
void settle(const Model& model, const FirmwareLoop& loop, FirmwareObserver& observer, std::vector<double>& xz, LoopCheck& out) {
    const size_t n = model.states.size(), q = loop.laws()[0]->law_states(), e = observer.states();
    const std::vector<double> x(xz.begin(), xz.begin() + static_cast<long>(n)), u(xz.begin() + static_cast<long>(n + q + e), xz.end());
    const FirmwareObserver::Settling settled = observer.settle(observer.sensed(x), u, kSettlingPeriods);
    // (x, the law's states, the observer's varied ones, u).
    const std::vector<double> w = observer.initial_states();
    xz.resize(n + q);
    xz.insert(xz.end(), w.begin(), w.end());
    xz.insert(xz.end(), u.begin(), u.end());
    if (settled.steady || settled.change <= 1e-6) return;
    if (settled.radius >= 1 - 1e-6)
        out.notes.push_back(fmt::format("the observer's covariance has no steady state at the operating point (update() has a mode "
                                        "that does not decay there: |eigenvalue| {:.6g}); held where {} periods leave it (it changed "
                                        "by {:.2g} of itself over the last {})", settled.radius, settled.periods, settled.change,
                                        settled.periods / 10));
    else
        out.notes.push_back(fmt::format("the observer's covariance has not settled in {} periods at the operating point (it changed "
                                        "by {:.2g} of itself over the last {}): held where it was", settled.periods, settled.change,
                                        settled.periods / 10));
}

// The observer a law with an estimator runs on, lowered; null (and a note) where the check
// cannot put it in the loop.
std::unique_ptr<FirmwareObserver> estimator(const Model& model, const Law& law, size_t laws, const std::vector<Observer>& observers,
                                            const std::shared_ptr<const lower::Module>& model_module, LoopCheck& out) {
    if (law.estimator.empty()) return nullptr;
    const auto o = std::find_if(observers.begin(), observers.end(), [&](const Observer& x) { return x.name == law.estimator; });
    const char* why = o == observers.end() ? "its observer was not given to the check"
                      : laws > 1            ? "the law runs with others"
                      : law.input_delay != 1 ? "input_delay = 0"
                                             : nullptr;
    if (why) {
        out.notes.push_back("the law's estimator `" + law.estimator + "` is not in this loop (" + why + "): checked on the measured state");
        return nullptr;
    }
    out.estimator = law.estimator;
    return std::make_unique<FirmwareObserver>(model, *o, out.period, model_module);
}

}  // namespace

LoopCheck check_loop(const Model& model, const std::vector<Law>& printed, size_t which, double period,
                     const std::vector<Observer>& observers) {
    try {
        std::vector<std::unique_ptr<FirmwareLaw>> lowered;
        std::vector<FirmwareLaw*> laws(printed.size(), nullptr);
        const auto model_module = std::make_shared<const lower::Module>(lower::lower_model(model));
        for (size_t k : companions(model, printed, which)) {
            lowered.push_back(std::make_unique<FirmwareLaw>(model, printed[k], control_period(printed[k]), model_module));
            laws[k] = lowered.back().get();
        }
        return check_loop(model, printed, which, period, laws, observers);
    } catch (const std::exception& e) {
        LoopCheck out;
        out.law = printed.at(which).name;
        out.period = period > 0 ? period : control_period(printed.at(which));
        out.why_not = std::string("the law cannot be lowered for the check: ") + e.what();
        return out;
    }
}

LoopCheck check_loop(const Model& model, const std::vector<Law>& printed, size_t which, double period,
                     const std::vector<FirmwareLaw*>& lowered, const std::vector<Observer>& observers) {
    LoopCheck out;
    const Law& checked = printed.at(which);
    out.law = checked.name;
    out.period = period > 0 ? period : control_period(checked);
    try {
        std::vector<FirmwareLaw*> laws;
        for (size_t k : companions(model, printed, which)) {
            laws.push_back(lowered.at(k));
            if (k != which) out.with.push_back(printed[k].name);
        }
        FirmwareLoop loop(model, laws, out.period);
        for (size_t j : loop.held_inputs()) out.held.push_back(model.inputs[j].name);
        const std::unique_ptr<FirmwareObserver> observer = estimator(model, checked, laws.size(), observers, laws[0]->model_module(), out);
        loop.estimate_with(observer.get());
        std::vector<double> xz = start(model, loop);
        const size_t n = model.states.size();
        if (observer) settle(model, loop, *observer, xz, out);
        std::string first_stage;  // the law's states alone; where that fails, the whole loop may still find them
        newton(loop, xz, n, scales(model, xz, n), n, first_stage);
        if (!newton(loop, xz, n, scales(model, xz, n), 0, out.why_not)) {
            out.why_not = "no closed-loop equilibrium: " + out.why_not;
            return out;
        }
        const std::vector<double> scale = scales(model, xz, n);
        for (size_t i = 0; i < xz.size(); ++i)  // what Newton leaves of an exact 0
            if (std::abs(xz[i]) <= 1e-12 * scale[i]) xz[i] = 0;
        out.x.assign(xz.begin(), xz.begin() + static_cast<long>(n));
        const size_t q = observer ? laws[0]->law_states() : xz.size() - n;
        out.z.assign(xz.begin() + static_cast<long>(n), xz.begin() + static_cast<long>(n + q));
        const size_t e = observer ? observer->states() : 0;
        out.w.assign(xz.begin() + static_cast<long>(n + q), xz.begin() + static_cast<long>(n + q + e));
        const std::vector<double> applied(xz.begin() + static_cast<long>(n + q + e), xz.end());
        const std::vector<double> memory(xz.begin() + static_cast<long>(n), xz.end());
        loop.hold_memory(loop.measured(out.x), memory);
        const FirmwareLaw::Step s = loop.step(loop.measured(out.x), memory);
        out.u = s.u, out.mode = s.mode;
        out.at = equilibrium_of(model, loop, out);
        if (s.mode.find("fault") != std::string::npos) {
            out.why_not = "the law is in its fault mode at the equilibrium (" + out.at + "): it has no finite value there";
            return out;
        }
        linearise_plant(model, out);
        if (!(observer ? linearise_estimated(model, loop, out, applied) : linearise_law(model, loop, out))) return out;
        analyse(model, loop, out);
        out.checked = true;
    } catch (const std::exception& e) {
        out.checked = false;
        out.why_not = std::string("the loop cannot be evaluated at the equilibrium: ") + e.what();
    }
    return out;
}

std::vector<LoopCheck> check_loops(const Model& model, const std::vector<Law>& printed, const std::vector<Observer>& observers) {
    std::vector<std::unique_ptr<FirmwareLaw>> lowered;
    std::vector<FirmwareLaw*> laws;
    std::string failed;  // a law the lowering refuses: every check says so
    try {
        const auto model_module = std::make_shared<const lower::Module>(lower::lower_model(model));  // once for every law
        for (const Law& law : printed) lowered.push_back(std::make_unique<FirmwareLaw>(model, law, control_period(law), model_module));
    } catch (const std::exception& e) {
        failed = e.what();
    }
    for (const auto& law : lowered) laws.push_back(law.get());
    std::vector<LoopCheck> out;
    for (size_t k = 0; k < printed.size(); ++k) {
        if (!failed.empty()) {
            out.emplace_back();
            out.back().law = printed[k].name, out.back().period = control_period(printed[k]);
            out.back().why_not = "the laws cannot be lowered for the check: " + failed;
            continue;
        }
        out.push_back(check_loop(model, printed, k, 0, laws, observers));
    }
    return out;
}

}  // namespace ctrlgen::check
