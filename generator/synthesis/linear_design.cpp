#include "synthesis/linear_design.hpp"

#include "analysis/controllability.hpp"
#include "analysis/linearization.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/zero_test.hpp"
#include "synthesis/placement.hpp"

#include <fmt/format.h>
#include <unsupported/Eigen/MatrixFunctions>

#include <algorithm>
#include <cmath>

namespace ctrlgen {

using namespace GiNaC;
using Eigen::MatrixXcd;
using Eigen::MatrixXd;

namespace {

// The point (x*, u*, no disturbance, the parameters' values) as exact_value_at() takes it.
lst design_point(const Model& model, const Equilibrium& e) {
    lst point = model.parameter_values();
    for (size_t i = 0; i < model.states.size(); ++i) point.append(model.states[i].symbol == e.x[i]);
    for (size_t j = 0; j < model.inputs.size(); ++j) point.append(model.inputs[j].symbol == e.u[j]);
    for (const Variable& d : model.disturbances) point.append(d.symbol == 0);
    return point;
}

// An entry of the linearisation at the point, exactly rounded: its value
// does not follow the order GiNaC sums the terms in.
MatrixXd values_at(const matrix& M, const lst& point) {
    MatrixXd out(M.rows(), M.cols());
    for (unsigned i = 0; i < M.rows(); ++i)
        for (unsigned j = 0; j < M.cols(); ++j) out(i, j) = exact_value_at(M(i, j), point);
    return out;
}

double positive_number(const ControllerKeys& keys, const std::string& key) {
    const Value* v = keys.get(key);
    if (!v) return 0;
    const double x = keys.number(*v, key);
    if (!(x > 0) || !std::isfinite(x)) keys.fail(*v, key, "must be a positive number (the control period, s)");
    return x;
}

// The set-point map of the tracked outputs: [A B; C 0] [Nx; Nu] = [0; I]
// (discrete: Ad - I for A), the least-change solution where there are more
// inputs than outputs.
MatrixXd set_point_map(const ControllerKeys& keys, const LinearPlant& plant) {
    const Eigen::Index n = plant.A.rows(), m = plant.B.cols(), p = plant.C.rows();
    MatrixXd M = MatrixXd::Zero(n + p, n + m), rhs = MatrixXd::Zero(n + p, p);
    M.topLeftCorner(n, n) = plant.discrete() ? MatrixXd(plant.Ad - MatrixXd::Identity(n, n)) : plant.A;
    M.topRightCorner(n, m) = plant.Bd;
    M.bottomLeftCorner(p, n) = plant.C;
    rhs.bottomRows(p) = MatrixXd::Identity(p, p);
    if (p > m) keys.fail(*keys.get("tracking"), "tracking", fmt::format("{} outputs tracked with {} inputs: name at most {} in `outputs`", p, m, m));
    const MatrixXd N = M.completeOrthogonalDecomposition().solve(rhs);
    if (!N.allFinite() || (M * N - rhs).norm() > 1e-9 * std::max(1.0, M.norm() * N.norm()))
        keys.fail(*keys.get("tracking"), "tracking",
                  "the inputs cannot hold the outputs at other set points near the equilibrium: [A B; C 0] is singular "
                  "(a transmission zero at s = 0); track other outputs");
    return N;
}

// Entries below 1e-10 of the largest set to 0, the others rounded to 10
// digits: what a solver leaves as 1e-17 for an exact 0, and its last bits,
// follow the build and the order GiNaC summed the entries in; the Gains and
// the report must not.
MatrixXd cleaned(MatrixXd M) {
    const double size = M.size() ? M.cwiseAbs().maxCoeff() : 0.0;
    for (Eigen::Index i = 0; i < M.rows(); ++i)
        for (Eigen::Index j = 0; j < M.cols(); ++j) M(i, j) = std::abs(M(i, j)) <= 1e-10 * size ? 0.0 : round_to_digits(M(i, j), 10);
    return M;
}

}  // namespace

void zero_order_hold(const MatrixXd& A, const MatrixXd& B, double period, MatrixXd& Ad, MatrixXd& Bd) {
    const Eigen::Index n = A.rows(), m = B.cols();
    MatrixXd augmented = MatrixXd::Zero(n + m, n + m);
    augmented.topLeftCorner(n, n) = A * period;
    augmented.topRightCorner(n, m) = B * period;
    const MatrixXd E = augmented.exp();
    Ad = E.topLeftCorner(n, n);
    Bd = E.topRightCorner(n, m);
}

LinearPlant linear_plant(const ControllerKeys& keys) {
    const Model& model = keys.model();
    LinearPlant plant;
    // The states [operating_point] gives are held at their values; the search
    // finds the others and the inputs (from the table's values, or 0).
    std::vector<ex> held;
    std::vector<double> values;
    for (const auto& [i, v] : model.operating_point.states) held.push_back(model.states[i].symbol), values.push_back(v);
    plant.at = find_equilibrium(model, held, values, false);
    if (!plant.at.found) keys.fail("no equilibrium to design at: " + plant.at.diagnostic);
    const lst point = design_point(model, plant.at);
    if (keys.get("outputs") && !keys.flag("tracking"))
        keys.fail(*keys.get("outputs"), "outputs", "names the outputs `tracking = true` follows; without it the law holds x*");
    if (keys.flag("tracking")) plant.tracked = keys.outputs();
    std::vector<ex> tracked;
    for (size_t k : plant.tracked) tracked.push_back(model.outputs[k].expr);
    const LinearizationExpressions jacobians = linearization_expressions(model, tracked);
    plant.A = values_at(jacobians.A, point);
    plant.B = values_at(jacobians.B, point);
    plant.period = positive_number(keys, "period");
    plant.Ad = plant.A, plant.Bd = plant.B;
    if (plant.discrete()) zero_order_hold(plant.A, plant.B, plant.period, plant.Ad, plant.Bd);
    if (!tracked.empty()) {
        plant.C = values_at(jacobians.C, point);
        for (const ex& h : tracked) plant.y.push_back(exact_value_at(h, point));
    }
    return plant;
}

bool not_stable(const LinearPlant& plant, std::complex<double> eigenvalue) {
    if (plant.discrete()) return std::abs(eigenvalue) >= 1 - 1e-12;
    return eigenvalue.real() >= -1e-9 * std::max(1.0, std::abs(eigenvalue));
}

std::string complex_text(std::complex<double> z) {
    if (z.imag() == 0) return stable_text(z.real());
    return stable_text(z.real()) + (z.imag() > 0 ? "+" : "-") + stable_text(std::abs(z.imag())) + "i";
}

std::string numbers_text(const MatrixXd& matrix) {
    const MatrixXd M = cleaned(matrix);
    std::string s = "[";
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
        s += i ? ", [" : "[";
        for (Eigen::Index j = 0; j < M.cols(); ++j) s += (j ? ", " : "") + stable_text(M(i, j));
        s += "]";
    }
    return s + "]";
}

std::string mode_text(const Model& model, std::complex<double> eigenvalue, const Eigen::VectorXcd& direction) {
    // Scaled so that its largest entry is 1: the text does not depend on the solver's phase.
    Eigen::Index largest = 0;
    direction.cwiseAbs().maxCoeff(&largest);
    const Eigen::VectorXcd v = direction / direction(largest);
    std::string along;
    for (Eigen::Index i = 0; i < v.size(); ++i) {
        if (std::abs(v(i)) < 1e-6) continue;
        const std::complex<double> c(round_to_digits(v(i).real(), 8), round_to_digits(v(i).imag(), 8));
        const bool real = std::abs(c.imag()) < 1e-6;
        const std::string coefficient = real ? stable_text(std::abs(c.real())) : "(" + complex_text(c) + ")";
        const bool minus = real && c.real() < 0;
        along += (along.empty() ? (minus ? "-" : "") : (minus ? " - " : " + ")) +
                 (coefficient == "1" ? "" : coefficient + " ") + model.states[static_cast<size_t>(i)].name;
    }
    return "eigenvalue " + complex_text(eigenvalue) + " (along " + along + ")";
}

void require_controllable(const ControllerKeys& keys, const LinearPlant& plant, bool every_mode, const std::string& what) {
    const Eigen::Index n = plant.Ad.rows(), m = plant.Bd.cols();
    const size_t rank = controllability_rank(plant.Ad, plant.Bd);
    if (rank == static_cast<size_t>(n)) return;
    // Hautus: the left null vector w of [A - lambda I, B] is the combination
    // w' x that no input moves.
    struct Mode {
        std::complex<double> lambda;
        double sigma;
        Eigen::VectorXcd w;
    };
    std::vector<Mode> modes;
    const double size = std::max(1e-300, (MatrixXd(n, n + m) << plant.Ad, plant.Bd).finished().norm());
    for (const std::complex<double>& lambda : sorted_eigenvalues(plant.Ad)) {
        if (lambda.imag() < 0) continue;  // its conjugate's mode
        bool repeated = false;
        for (const Mode& known : modes) repeated = repeated || std::abs(known.lambda - lambda) <= 1e-9 * std::max(1.0, std::abs(lambda));
        if (repeated) continue;
        MatrixXcd M(n, n + m);
        M << plant.Ad.cast<std::complex<double>>() - lambda * MatrixXcd::Identity(n, n), plant.Bd.cast<std::complex<double>>();
        const Eigen::JacobiSVD<MatrixXcd> svd(M, Eigen::ComputeFullU);
        modes.push_back({lambda, svd.singularValues()(n - 1) / size, svd.matrixU().col(n - 1).conjugate()});
    }
    std::stable_sort(modes.begin(), modes.end(), [](const Mode& a, const Mode& b) { return a.sigma < b.sigma; });
    std::string named;
    for (size_t k = 0; k < modes.size(); ++k) {
        // The modes Hautus finds, at least the n - rank the rank says are there.
        if (!(modes[k].sigma <= 1e-8 || k < static_cast<size_t>(n) - rank)) break;
        if (every_mode || not_stable(plant, modes[k].lambda)) named += (named.empty() ? "" : "; ") + mode_text(keys.model(), modes[k].lambda, modes[k].w);
    }
    if (named.empty()) return;  // only stable modes are out of reach: stabilisable
    keys.fail(fmt::format("the plant linearised at the equilibrium ({}) is not {}: no input reaches {} "
                          "(controllability rank {} of {}{}); {} needs every {}mode reached: "
                          "choose other inputs or another [operating_point]",
                          equilibrium_text(keys.model(), plant.at), every_mode ? "controllable" : "stabilisable", named, rank, n,
                          plant.discrete() ? fmt::format(", sampled with period {}", plant.period) : "", what,
                          every_mode ? "" : (plant.discrete() ? "|z| >= 1 " : "unstable or marginal ")));
}

namespace {

// An equilibrium value as a Gains field (the set point can be moved at run
// time) where it is not 0; a 0 is a 0 in the law, which then costs nothing.
ex equilibrium_value(Law& law, const std::string& name, double value, const std::string& doc) {
    return value == 0 ? ex(0) : add_parameter(law, name, value, doc);
}

std::string with_unit(const std::string& text, const std::string& unit) { return unit.empty() ? text : text + " [" + unit + "]"; }

// The references of the tracked outputs and the feedforward N (r - y*) in u;
// the report's paragraph on it.
std::string add_tracking(const ControllerKeys& keys, const LinearPlant& plant, const MatrixXd& K, Law& law, std::vector<ex>& u) {
    const Model& model = keys.model();
    const Eigen::Index n = plant.A.rows(), m = plant.B.cols();
    const MatrixXd Nxu = set_point_map(keys, plant);
    const MatrixXd N = cleaned(Nxu.bottomRows(m) + K * Nxu.topRows(n));
    for (size_t l = 0; l < plant.tracked.size(); ++l) {
        const Output& y = model.outputs[plant.tracked[l]];
        const ex r = add_reference(law, model, y.name, 0).derivatives[0];
        const ex y_eq = equilibrium_value(law, y.name + "_eq", round_to_digits(plant.y[l], 12),
                                          with_unit("value of output " + y.name + " at the equilibrium", y.unit));
        for (size_t j = 0; j < u.size(); ++j) {
            const ex gain = add_parameter(law, "n_" + model.inputs[j].name + "_" + y.name, N(Eigen::Index(j), Eigen::Index(l)),
                                          "feedforward of the reference of " + y.name + " to " + model.inputs[j].name);
            u[j] += gain * (r - y_eq);
        }
    }
    return "Tracking: the set point of the linearisation for the reference r is x = x* + Nx (r - y*), u = u* + Nu (r - y*) "
           "([A B; C 0] [Nx; Nu] = [0; I]" + std::string(plant.discrete() ? " with Ad - I for A" : "") +
           "), so u = u* - K (x - x*) + N (r - y*) with N = Nu + K Nx = " + numbers_text(N) + ".";
}

// Every model parameter the equilibrium or the linearisation depends on went into numbers.
void add_design_time_parameters(const Model& model, const LinearPlant& plant, Law& law) {
    for (const Parameter& q : model.parameters) {
        bool used = false;
        for (unsigned i = 0; i < model.rate.rows() && !used; ++i) used = depends_on(without_definitions(model.rate(i, 0)), lst{q.symbol});
        for (size_t k : plant.tracked) used = used || depends_on(without_definitions(model.outputs[k].expr), lst{q.symbol});
        if (used) add_design_time(law, q, q.value, "in the equilibrium and the linearisation the gains were computed at");
    }
}

// The eigenvalues of Ad - Bd K (A - B K), to 8 digits: the gains' rounding
// to 10 moves them in the ninth, and the report must not follow it.
LinearisedClosedLoop closed_loop_of(const Model& model, const LinearPlant& plant, const MatrixXd& K) {
    LinearisedClosedLoop loop{equilibrium_text(model, plant.at), plant.discrete(), plant.period, {}};
    const std::vector<std::complex<double>> values = sorted_eigenvalues(plant.Ad - plant.Bd * K);
    MatrixXd parts(2, static_cast<Eigen::Index>(values.size()));
    for (size_t k = 0; k < values.size(); ++k) parts(0, Eigen::Index(k)) = values[k].real(), parts(1, Eigen::Index(k)) = values[k].imag();
    parts = cleaned(parts);
    for (Eigen::Index k = 0; k < parts.cols(); ++k)
        loop.eigenvalues.emplace_back(round_to_digits(parts(0, k), 8), round_to_digits(parts(1, k), 8));
    return loop;
}

}  // namespace

Law linear_law(const ControllerKeys& keys, const LinearPlant& plant, const MatrixXd& K_designed, const std::string& doc,
               const std::string& summary) {
    const Model& model = keys.model();
    const size_t n = model.states.size(), m = model.inputs.size();
    Law law;
    law.name = keys.request().name;
    law.method = keys.request().method;
    law.doc = doc;
    for (const State& s : model.states) law.measurements.push_back(s);
    for (const Variable& u : model.inputs) law.plant_inputs.push_back(u.name);
    // 10 digits: the solver's last bits follow the build, the Gains must not.
    const MatrixXd K = cleaned(K_designed);
    std::vector<ex> u(m), x_eq(n);
    for (size_t i = 0; i < n; ++i) {
        const State& s = model.states[i];
        x_eq[i] = equilibrium_value(law, s.name + "_eq", plant.at.x[i], with_unit("equilibrium value of " + s.name + " the gains were designed at", s.unit));
    }
    for (size_t j = 0; j < m; ++j) {
        const Variable& input = model.inputs[j];
        u[j] = equilibrium_value(law, input.name + "_eq", plant.at.u[j], with_unit("equilibrium value of " + input.name, input.unit));
        // K (x - x*), the difference first: float keeps the digits of a small deviation from a large x*.
        for (size_t i = 0; i < n; ++i)
            u[j] -= add_parameter(law, "k_" + input.name + "_" + model.states[i].name, K(Eigen::Index(j), Eigen::Index(i)),
                                  "gain of " + input.name + " on " + model.states[i].name + " - " + model.states[i].name + "_eq") *
                    (model.states[i].symbol - x_eq[i]);
    }
    const std::string tracking = plant.tracked.empty() ? "" : add_tracking(keys, plant, K, law, u);
    law.modes.push_back({"linear", {}, u, plant.tracked.empty() ? "u = u* - K (x - x*)" : "u = u* - K (x - x*) + N (r - y*)"});
    add_design_time_parameters(model, plant, law);
    law.closed_loop = closed_loop_of(model, plant, K);

    std::string eigenvalues;
    for (const auto& z : law.closed_loop->eigenvalues) eigenvalues += (eigenvalues.empty() ? "" : ", ") + complex_text(z);
    law.report.push_back({"Equilibrium (from " + plant.at.how + "): " + law.closed_loop->at + ". Linearised there: A = " +
                              numbers_text(plant.A) + ", B = " + numbers_text(plant.B) + "." +
                              (plant.discrete() ? fmt::format(" Sampled with period T = {} (zero-order hold, exactly: "
                                                              "[[Ad, Bd], [0, I]] = exp([[A, B], [0, 0]] T)): Ad = {}, Bd = {}.",
                                                              plant.period, numbers_text(plant.Ad), numbers_text(plant.Bd))
                                                : ""),
                          {}});
    law.report.push_back({summary, {}});
    law.report.push_back({"u = u* - K (x - x*) with K = " + numbers_text(K) + " (the Gains k_<input>_<state>). Closed-loop eigenvalues at the equilibrium (" +
                              (plant.discrete() ? "z of Ad - Bd K" : "s of A - B K") + "): " + eigenvalues + "." +
                              (plant.discrete() ? fmt::format(" Call step() with dt = {}: the gains hold for that period.", plant.period) : ""),
                          {}});
    if (!tracking.empty()) law.report.push_back({tracking, {}});
    return law;
}

}  // namespace ctrlgen
