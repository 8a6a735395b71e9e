// The composed discrete loop and its frequency responses on the unit circle
// z = e^{jwT}: sensitivities, the loop broken at one input, margins, peaks.
#include "check/loop.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

namespace ctrlgen::check {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;
using Index = Eigen::Index;

ComposedLoop compose(const LinearLoop& loop) {
    const Index n = loop.Ad.rows(), m = loop.Bd.cols(), q = loop.Zz.rows();
    const bool estimated = loop.estimator.has_value();
    const MatrixXd sensors = estimated ? loop.estimator->sensors : loop.C;
    const Index s = sensors.rows(), e = estimated ? loop.estimator->Ww.rows() : 0, p = estimated ? m : 0;
    const Index N = n + m + q + p + e, iv = n, iz = n + m, ip = n + m + q, iw = ip + p;
    // What the law reads, l = Lx x + Lp p + Lw w (+ Ly times a disturbance of the sensors).
    const MatrixXd Ly = estimated ? loop.estimator->Xy : MatrixXd::Identity(s, s);
    const MatrixXd Lx = Ly * sensors;
    ComposedLoop out{MatrixXd::Zero(N, N), MatrixXd::Zero(N, m), MatrixXd::Zero(m, N), MatrixXd::Zero(N, s), MatrixXd::Zero(s, N)};
    MatrixXd& A = out.A;
    A.block(0, 0, n, n) = loop.Ad;
    A.block(0, iv, n, m) = loop.Bd;
    A.block(iv, 0, m, n) = loop.Ky * Lx;
    A.block(iv, iz, m, q) = loop.Kz;
    A.block(iz, 0, q, n) = loop.Zy * Lx;
    A.block(iz, iz, q, q) = loop.Zz;
    if (estimated) {
        const EstimatorBlock& b = *loop.estimator;
        for (const auto& [row, K] : {std::pair<Index, const MatrixXd*>{iv, &loop.Ky}, {iz, &loop.Zy}}) {
            A.block(row, ip, K->rows(), p) = *K * b.Xu;
            A.block(row, iw, K->rows(), e) = *K * b.Xw;
        }
        A.block(ip, iv, p, m) = MatrixXd::Identity(m, m);  // p+ = v: the input applied over the period that ends
        A.block(iw, 0, e, n) = b.Wy * sensors;
        A.block(iw, ip, e, p) = b.Wu;
        A.block(iw, iw, e, e) = b.Ww;
        out.B_sensor.block(iw, 0, e, s) = b.Wy;
    }
    out.B_input.block(0, 0, n, m) = loop.Bd;
    out.C_input.block(0, iv, m, m) = MatrixXd::Identity(m, m);
    out.B_sensor.block(iv, 0, m, s) = loop.Ky * Ly;
    out.B_sensor.block(iz, 0, q, s) = loop.Zy * Ly;
    out.C_sensor.block(0, 0, s, n) = sensors;
    return out;
}

namespace {

std::complex<double> on_circle(double period, double omega) { return std::polar(1.0, omega * period); }

// C (zI - A)^-1 B for many z: A reduced once to Hessenberg form H = Q' A Q,
// so that each z costs a Hessenberg solve (O(N^2)), not an LU (O(N^3)).
class Resolvent {
public:
    Resolvent(const MatrixXd& A, const MatrixXd& B, const MatrixXd& C) {
        const Eigen::HessenbergDecomposition<MatrixXd> hessenberg(A);
        const MatrixXd Q = hessenberg.matrixQ();
        H_ = hessenberg.matrixH();
        QB_ = (Q.transpose() * B).cast<std::complex<double>>();
        CQ_ = (C * Q).cast<std::complex<double>>();
    }
    MatrixXcd operator()(std::complex<double> z) const {
        const Index N = H_.rows();
        MatrixXcd M = -H_.cast<std::complex<double>>(), X = QB_;
        M.diagonal().array() += z;
        // Gaussian elimination of the one subdiagonal, pivoting between neighbouring rows.
        for (Index k = 0; k + 1 < N; ++k) {
            if (std::abs(M(k + 1, k)) > std::abs(M(k, k))) M.row(k).swap(M.row(k + 1)), X.row(k).swap(X.row(k + 1));
            if (M(k + 1, k) == 0.0) continue;
            const std::complex<double> factor = M(k + 1, k) / M(k, k);
            M.row(k + 1).tail(N - k) -= factor * M.row(k).tail(N - k);
            X.row(k + 1) -= factor * X.row(k);
        }
        return CQ_ * M.triangularView<Eigen::Upper>().solve(X);
    }

private:
    MatrixXd H_;
    MatrixXcd QB_, CQ_;
};

// I + C (zI - A)^-1 B at z = e^{jwT}.
MatrixXcd sensitivity(const Resolvent& resolvent, double period, double omega) {
    const MatrixXcd G = resolvent(on_circle(period, omega));
    return MatrixXcd::Identity(G.rows(), G.rows()) + G;
}

// The square root of the largest eigenvalue of S* S (Hermitian): the largest singular value, for less than an SVD costs.
double largest_singular_value(const MatrixXcd& S) {
    if (S.size() == 0) return 0;
    if (S.size() == 1) return std::abs(S(0, 0));
    const Eigen::SelfAdjointEigenSolver<MatrixXcd> solver(S.adjoint() * S, Eigen::EigenvaluesOnly);
    return std::sqrt(std::max(0.0, solver.eigenvalues().maxCoeff()));
}

// The root of f between a and b (f(a), f(b) of opposite signs), in log w.
double bisect(const std::function<double(double)>& f, double a, double b) {
    double fa = f(a);
    for (int i = 0; i < 45; ++i) {
        const double mid = std::sqrt(a * b), fm = f(mid);
        if ((fm < 0) == (fa < 0)) {
            a = mid, fa = fm;
        } else {
            b = mid;
        }
    }
    return std::sqrt(a * b);
}

// L_j at DC (z = 1), where the loop has no integrator; nullopt where it has.
std::optional<std::complex<double>> loop_gain_at_dc(const ComposedLoop& loop, size_t input) {
    const Index j = static_cast<Index>(input), N = loop.A.rows();
    const MatrixXd Aj = loop.A - loop.B_input.col(j) * loop.C_input.row(j);
    const Eigen::FullPivLU<MatrixXd> lu(MatrixXd::Identity(N, N) - Aj);
    if (lu.rcond() < 1e-12) return std::nullopt;
    const double g = (loop.C_input.row(j) * lu.solve(loop.B_input.col(j)))(0, 0);
    return std::complex<double>(-g, 0);
}

}  // namespace

MatrixXcd input_sensitivity(const ComposedLoop& loop, double period, double omega) {
    return sensitivity(Resolvent(loop.A, loop.B_input, loop.C_input), period, omega);
}

MatrixXcd sensor_sensitivity(const ComposedLoop& loop, double period, double omega) {
    return sensitivity(Resolvent(loop.A, loop.B_sensor, loop.C_sensor), period, omega);
}

namespace {

// Broken at input j: the plant receives the disturbance there, not v_j; L_j is minus what returns to v_j.
Resolvent broken_at(const ComposedLoop& loop, size_t input) {
    const Index j = static_cast<Index>(input);
    return Resolvent(loop.A - loop.B_input.col(j) * loop.C_input.row(j), loop.B_input.col(j), loop.C_input.row(j));
}

}  // namespace

std::complex<double> loop_gain(const ComposedLoop& loop, size_t input, double period, double omega) {
    return -broken_at(loop, input)(on_circle(period, omega))(0, 0);
}

std::vector<double> frequency_grid(const std::vector<std::complex<double>>& eigenvalues, double period) {
    const double nyquist = M_PI / period;
    double slowest = nyquist;
    std::vector<double> modes;
    for (const std::complex<double>& z : eigenvalues) {
        if (std::abs(z) < 1e-300) continue;
        const std::complex<double> s = std::log(z) / period;
        if (std::abs(s) > 0) slowest = std::min(slowest, std::abs(s));
        for (double w : {std::abs(s.imag()), std::abs(s)})
            if (w > 0 && w < nyquist) modes.push_back(w);
    }
    const double low = std::clamp(slowest / 100, nyquist * 1e-9, nyquist * 1e-3);
    const int points = static_cast<int>(std::ceil(100 * std::log10(nyquist / low)));
    std::vector<double> grid;
    for (int k = 0; k < points; ++k) grid.push_back(low * std::pow(nyquist / low, static_cast<double>(k) / points));
    for (double w : modes)
        if (w >= low) grid.push_back(w);
    std::sort(grid.begin(), grid.end());
    grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
    grid.push_back(nyquist);
    return grid;
}

InputMargins margins(const ComposedLoop& loop, size_t input, double period, const std::vector<double>& grid) {
    InputMargins out;
    const Resolvent broken = broken_at(loop, input);
    const auto L = [&](double w) { return -broken(on_circle(period, w))(0, 0); };
    // A crossing of the negative real axis at w: the gain may change by 1/|L| there.
    // A gain of a million or more (a near-integrator at DC) is left out: a lower margin of -120 dB says nothing.
    const auto phase_crossing = [&](std::complex<double> l) {
        if (!(l.real() < 0) || std::abs(l) >= 1e6) return;
        const double factor = 1 / std::abs(l);
        if (factor > 1) out.upper_gain = std::min(out.upper_gain.value_or(INFINITY), factor);
        if (factor < 1) out.lower_gain = std::max(out.lower_gain.value_or(0.0), factor);
    };
    if (const auto dc = loop_gain_at_dc(loop, input)) phase_crossing(*dc);
    phase_crossing(std::complex<double>(L(grid.back()).real(), 0));  // z = -1: L is real there
    std::vector<std::complex<double>> values;
    for (double w : grid) values.push_back(L(w));
    values.back() = {values.back().real(), 0};
    double least_delay = INFINITY;
    for (size_t k = 0; k + 1 < grid.size(); ++k) {
        const std::complex<double> a = values[k], b = values[k + 1];
        if ((a.imag() < 0 && b.imag() > 0) || (a.imag() > 0 && b.imag() < 0))
            phase_crossing(L(bisect([&](double w) { return L(w).imag(); }, grid[k], grid[k + 1])));
        const double ga = std::log(std::abs(a)), gb = std::log(std::abs(b));
        if ((ga < 0) == (gb < 0) || !std::isfinite(ga) || !std::isfinite(gb)) continue;
        const double wc = bisect([&](double w) { return std::log(std::abs(L(w))); }, grid[k], grid[k + 1]);
        // The lag that puts L through -1 there, in [0, 360): a delay adds lag w tau; a rotation either way
        // (the phase margin) needs the lag or 360 minus it.
        double lag = std::fmod(180 + std::arg(L(wc)) * 180 / M_PI, 360.0);
        if (lag < 0) lag += 360;
        const double pm = std::min(lag, 360 - lag);
        if (!out.phase_margin_deg || pm < *out.phase_margin_deg) out.phase_margin_deg = pm, out.crossover = wc;
        least_delay = std::min(least_delay, lag * M_PI / 180 / wc);
    }
    if (out.phase_margin_deg) out.delay_margin = least_delay;
    return out;
}

Peak sensitivity_peak(const ComposedLoop& loop, double period, const std::vector<double>& grid, bool at_input) {
    const Resolvent resolvent = at_input ? Resolvent(loop.A, loop.B_input, loop.C_input) : Resolvent(loop.A, loop.B_sensor, loop.C_sensor);
    const auto sigma = [&](double w) { return largest_singular_value(sensitivity(resolvent, period, w)); };
    std::vector<double> values;
    for (double w : grid) values.push_back(sigma(w));
    // The three largest local maxima of the grid, each refined by a golden-section search between its neighbours.
    std::vector<size_t> maxima;
    for (size_t k = 0; k < grid.size(); ++k)
        if ((k == 0 || values[k] >= values[k - 1]) && (k + 1 == grid.size() || values[k] >= values[k + 1])) maxima.push_back(k);
    std::stable_sort(maxima.begin(), maxima.end(), [&](size_t a, size_t b) { return values[a] > values[b]; });
    Peak best;
    for (size_t i = 0; i < maxima.size() && i < 3; ++i) {
        const size_t k = maxima[i];
        double a = std::log(grid[k == 0 ? 0 : k - 1]), b = std::log(grid[std::min(k + 1, grid.size() - 1)]);
        const double ratio = (std::sqrt(5.0) - 1) / 2;
        for (int it = 0; it < 40 && b - a > 1e-12; ++it) {
            const double c = b - ratio * (b - a), d = a + ratio * (b - a);
            if (sigma(std::exp(c)) > sigma(std::exp(d))) b = d;
            else a = c;
        }
        const double w = std::exp((a + b) / 2), v = std::max(sigma(w), values[k]);
        if (v > best.value) best = {v, v == values[k] ? grid[k] : w};
    }
    return best;
}

std::vector<SensitivityPoint> sensitivity_curve(const LoopCheck& check, int points) {
    if (!check.checked || points < 2) return {};
    const ComposedLoop loop = compose(check.loop);
    const Resolvent at_input(loop.A, loop.B_input, loop.C_input), at_sensors(loop.A, loop.B_sensor, loop.C_sensor);
    const double low = frequency_grid(check.eigenvalues, check.period).front(), high = M_PI / check.period;
    std::vector<SensitivityPoint> out;
    for (int k = 0; k < points; ++k) {
        const double w = low * std::pow(high / low, static_cast<double>(k) / (points - 1));
        out.push_back({w / (2 * M_PI), largest_singular_value(sensitivity(at_input, check.period, w)),
                       largest_singular_value(sensitivity(at_sensors, check.period, w))});
    }
    return out;
}

}  // namespace ctrlgen::check
