// The loop checked at the operating point (generator/check/loop.hpp): the
// margins of a textbook loop against their closed forms, the composition
// with an estimator against the separation principle, and the linearised
// loop of laws of specs/ against the NONLINEAR loop the firmware runs (the
// plant integrated by RK4 between samples, the lowered step() at every
// sample, its u applied a period later): the decay of a small deviation
// and the sensitivity measured from the steady-state response to a small
// sinusoidal input disturbance.
#include "check/loop.hpp"
#include "spec/parse.hpp"
#include "support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <complex>

namespace ctrlgen {
namespace {

using test::close;
using test::compiled;

std::vector<Law> printed_laws(const Compiled& c) {
    std::vector<Law> out;
    for (const Law& law : c.laws) out.push_back(printed_law(c.model, law));
    return out;
}

size_t law_index(const Compiled& c, const std::string& name) {
    for (size_t k = 0; k < c.laws.size(); ++k)
        if (c.laws[k].name == name) return k;
    throw std::runtime_error("no law " + name);
}

// x' = -a x + b u with u = -kp x: sampled at T, ZOH, one sample of delay,
// L(z) = kp g / (z (z - f)), f = e^{-aT}, g = b (1 - f)/a. The loop is
// critical where kp g = 1 (z^2 - f z + kp g on the unit circle: the gain
// margin 1/(kp g)); |L| = 1 where |e^{jwT} - f| = kp g, and there arg L =
// -wT - arg(e^{jwT} - f).
TEST(Loop, MarginsOfAFirstOrderPlantWithOneSampleOfDelayAreTheClosedForms) {
    const double a = 2, b = 3, kp = 20, T = 0.01;
    const std::string spec = "name = \"first_order\"\n[parameters]\na = { value = 2.0 }\nb = { value = 3.0 }\n"
                             "[[state]]\nname = \"x\"\nrate = \"-a*x + b*u\"\n[[input]]\nname = \"u\"\n"
                             "[[output]]\nname = \"y\"\nexpr = \"x\"\n"
                             "[[controller]]\nname = \"p\"\nmethod = \"pid\"\ngains = [20, 0, 0]\n";
    const Compiled c = compile_model(parse_spec(spec, "first_order.toml"));
    const std::vector<Law> laws = printed_laws(c);
    const check::LoopCheck loop = check::check_loop(c.model, laws, 0, T);
    ASSERT_TRUE(loop.checked) << loop.why_not;
    const double f = std::exp(-a * T), g = b * (1 - f) / a, kg = kp * g;
    // The closed loop: z^2 - f z + kp g.
    const std::complex<double> root = (f + std::sqrt(std::complex<double>(f * f - 4 * kg))) / 2.0;
    ASSERT_EQ(loop.eigenvalues.size(), 2u);
    EXPECT_TRUE(close(std::abs(loop.eigenvalues[0]), std::abs(root), 1e-9));
    EXPECT_TRUE(close(loop.eigenvalues[0].real(), root.real(), 1e-9));
    ASSERT_EQ(loop.margins.size(), 1u);
    const check::InputMargins& m = loop.margins[0];
    ASSERT_TRUE(m.upper_gain.has_value());
    EXPECT_TRUE(close(*m.upper_gain, 1 / kg, 1e-7));
    EXPECT_FALSE(m.lower_gain.has_value());  // a stable plant: no lower limit
    const double wc = std::acos((1 + f * f - kg * kg) / (2 * f)) / T;
    const double phase = -wc * T - std::arg(std::polar(1.0, wc * T) - f);
    ASSERT_TRUE(m.phase_margin_deg.has_value());
    EXPECT_TRUE(close(m.crossover, wc, 1e-7));
    EXPECT_TRUE(close(*m.phase_margin_deg, 180 + phase * 180 / M_PI, 1e-7));
    EXPECT_TRUE(close(*m.delay_margin, (M_PI + phase) / wc, 1e-7));
    // S = 1/(1 + L) at the plant input: its peak against a dense sweep of the closed form.
    double peak = 0;
    for (int k = 1; k <= 200000; ++k) {
        const double w = M_PI / T * k / 200000;
        const std::complex<double> z = std::polar(1.0, w * T);
        peak = std::max(peak, std::abs(1.0 / (1.0 + kg / (z * (z - f)))));
    }
    EXPECT_TRUE(close(loop.input_peak.value, peak, 1e-6));
    EXPECT_EQ(loop.zone, check::zone_of(peak));
}

// A Luenberger observer as the estimator block: x^_k = xbar + L (y_k - C
// xbar), xbar = Ad x^_{k-1} + Bd u (the input over the period that ended).
// The estimation error obeys e_k = (I - L C) Ad e_{k-1} whatever the law
// does, so the composed loop's eigenvalues are the state-feedback loop's
// (with its delay) and those of (I - L C) Ad.
TEST(Loop, AnEstimatorBlockAddsTheObserversEigenvaluesToTheLoops) {
    const double T = 0.01;
    check::LinearLoop loop;
    loop.period = T;
    loop.Ad = (Eigen::MatrixXd(2, 2) << 1, T, 0, 1).finished();  // a double integrator
    loop.Bd = (Eigen::MatrixXd(2, 1) << T * T / 2, T).finished();
    loop.C = Eigen::MatrixXd::Identity(2, 2);
    loop.Ky = (Eigen::MatrixXd(1, 2) << -30, -8).finished();
    loop.Kz = Eigen::MatrixXd::Zero(1, 0), loop.Zy = Eigen::MatrixXd::Zero(0, 2), loop.Zz = Eigen::MatrixXd::Zero(0, 0);
    const Eigen::VectorXcd feedback = Eigen::EigenSolver<Eigen::MatrixXd>(check::compose(loop).A).eigenvalues();
    const Eigen::MatrixXd C = (Eigen::MatrixXd(1, 2) << 1, 0).finished(), L = (Eigen::MatrixXd(2, 1) << 0.5, 8).finished();
    const Eigen::MatrixXd E = Eigen::MatrixXd::Identity(2, 2) - L * C;
    loop.estimator = check::EstimatorBlock{C, E * loop.Ad, L, E * loop.Bd, E * loop.Ad, L, E * loop.Bd};
    const check::ComposedLoop composed = check::compose(loop);
    ASSERT_EQ(composed.A.rows(), 2 + 1 + 0 + 1 + 2);
    const Eigen::VectorXcd all = Eigen::EigenSolver<Eigen::MatrixXd>(composed.A).eigenvalues();
    const Eigen::VectorXcd observer = Eigen::EigenSolver<Eigen::MatrixXd>(E * loop.Ad).eigenvalues();
    std::vector<std::complex<double>> expected(feedback.data(), feedback.data() + feedback.size());
    expected.insert(expected.end(), observer.data(), observer.data() + observer.size());
    expected.push_back(0);  // p+ = v: the input of the period before, which nothing but the observer reads
    ASSERT_EQ(static_cast<size_t>(all.size()), expected.size());
    for (const std::complex<double>& z : expected) {
        double nearest = INFINITY;
        for (Eigen::Index i = 0; i < all.size(); ++i) nearest = std::min(nearest, std::abs(all(i) - z));
        EXPECT_LT(nearest, 1e-6) << z;
    }
}

// The nonlinear loop the firmware runs, from the check's equilibrium.
class NonlinearLoop {
public:
    NonlinearLoop(const Model& model, const check::FirmwareLoop& loop, const check::LoopCheck& at, int substeps)
        : loop_(loop), x_(at.x), v_(at.u), z_(at.z), substeps_(substeps) {
        static_cast<void>(model);
        if (loop.observer()) {  // the law's states, the observer's, the input of the period before
            z_.insert(z_.end(), at.w.begin(), at.w.end());
            z_.insert(z_.end(), at.u.begin(), at.u.end());
        }
    }
    // One period: the law's step() at y_k, the plant over [t_k, t_k+1] with v + d held, then v = the law's u.
    // With an estimator, the memory's last entries are the input the plant received over the period that
    // ends with the next sample: v as commanded (the firmware does not know d).
    void period(const std::vector<double>& d) {
        check::FirmwareLaw::Step s = loop_.step(loop_.measured(x_), z_);
        if (loop_.observer()) std::copy(v_.begin(), v_.end(), s.z.end() - static_cast<long>(v_.size()));
        std::vector<double> applied = v_;
        for (size_t j = 0; j < d.size(); ++j) applied[j] += d[j];
        applied_ = applied;
        const double h = loop_.period() / substeps_;
        for (int k = 0; k < substeps_; ++k) x_ = rk4(x_, applied, h);
        v_ = s.u, z_ = s.z;
    }
    std::vector<double>& x() { return x_; }
    std::vector<double>& v() { return v_; }
    std::vector<double>& z() { return z_; }
    const std::vector<double>& applied() const { return applied_; }

private:
    std::vector<double> rk4(const std::vector<double>& x, const std::vector<double>& u, double h) const {
        const auto plus = [](std::vector<double> a, const std::vector<double>& b, double s) {
            for (size_t i = 0; i < a.size(); ++i) a[i] += s * b[i];
            return a;
        };
        const auto k1 = loop_.rate(x, u), k2 = loop_.rate(plus(x, k1, h / 2), u), k3 = loop_.rate(plus(x, k2, h / 2), u),
                   k4 = loop_.rate(plus(x, k3, h), u);
        std::vector<double> next = x;
        for (size_t i = 0; i < x.size(); ++i) next[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
        return next;
    }
    const check::FirmwareLoop& loop_;
    std::vector<double> x_, v_, z_, applied_;
    int substeps_;
};

struct Checked {
    const Compiled& c;
    std::vector<Law> laws;
    check::LoopCheck check;
    std::vector<std::unique_ptr<check::FirmwareLaw>> lowered;
    std::unique_ptr<check::FirmwareObserver> observer;
    std::unique_ptr<check::FirmwareLoop> loop;
};

Checked checked_in(const Compiled& c, const std::string& law, double period) {
    Checked out{c, printed_laws(c), {}, {}, nullptr, nullptr};
    const size_t k = law_index(c, law);
    out.check = check::check_loop(c.model, out.laws, k, period, c.observers);
    if (!out.check.checked) return out;
    std::vector<check::FirmwareLaw*> group;
    for (size_t i : check::companions(c.model, out.laws, k)) {
        out.lowered.push_back(std::make_unique<check::FirmwareLaw>(c.model, out.laws[i], out.check.period));
        group.push_back(out.lowered.back().get());
    }
    out.loop = std::make_unique<check::FirmwareLoop>(c.model, group, out.check.period);
    out.loop->hold_inputs_at(out.check.u);
    out.loop->track_outputs_at(out.check.x);
    for (const Observer& o : c.observers)
        if (o.name == out.check.estimator) {
            out.observer = std::make_unique<check::FirmwareObserver>(c.model, o, out.check.period);
            out.observer->settle(out.observer->sensed(out.check.x), out.check.u, 10000);  // its covariance as the check held it
            out.loop->estimate_with(out.observer.get());
        }
    return out;
}

Checked checked(const std::string& spec, const std::string& law, double period) { return checked_in(compiled(spec), law, period); }

// The deviation (x, v, z) - equilibrium, scaled by the check's state scale.
double deviation(NonlinearLoop& run, const check::LoopCheck& at) {
    double sum = 0;
    for (size_t i = 0; i < at.x.size(); ++i) sum += std::pow(run.x()[i] - at.x[i], 2);
    for (size_t j = 0; j < at.u.size(); ++j) sum += std::pow(run.v()[j] - at.u[j], 2);
    for (size_t k = 0; k < at.z.size(); ++k) sum += std::pow(run.z()[k] - at.z[k], 2);
    return std::sqrt(sum);
}

// From the equilibrium plus a small deviation along the slowest mode (real),
// the nonlinear loop's deviation decays at that mode's rate |z|^k.
void expect_decay_at_the_predicted_rate(const std::string& spec, const std::string& law, double period, int periods, double size) {
    Checked c = checked(spec, law, period);
    ASSERT_TRUE(c.check.checked) << c.check.why_not;
    ASSERT_TRUE(c.check.stable);
    const check::ComposedLoop composed = check::compose(c.check.loop);
    const Eigen::EigenSolver<Eigen::MatrixXd> solver(composed.A);
    Eigen::Index slowest = 0;
    solver.eigenvalues().cwiseAbs().maxCoeff(&slowest);
    const std::complex<double> z = solver.eigenvalues()(slowest);
    ASSERT_LT(std::abs(z.imag()), 1e-12) << "the slowest mode is to be real";
    Eigen::VectorXd mode = solver.eigenvectors().col(slowest).real();
    mode *= size / mode.norm();
    NonlinearLoop run(c.c.model, *c.loop, c.check, 4);
    const size_t n = c.check.x.size(), m = c.check.u.size();
    for (size_t i = 0; i < n; ++i) run.x()[i] += mode(static_cast<Eigen::Index>(i));
    for (size_t j = 0; j < m; ++j) run.v()[j] += mode(static_cast<Eigen::Index>(n + j));
    for (size_t k = 0; k < c.check.z.size(); ++k) run.z()[k] += mode(static_cast<Eigen::Index>(n + m + k));
    const double start = deviation(run, c.check);
    const std::vector<double> none(m, 0.0);
    for (int k = 0; k < periods; ++k) run.period(none);
    const double measured = std::log(deviation(run, c.check) / start) / (periods * c.check.period);
    const double predicted = std::log(std::abs(z)) / c.check.period;
    EXPECT_TRUE(close(measured, predicted, 1e-3)) << spec << " " << law << ": s measured " << measured << ", predicted " << predicted;
}

TEST(Loop, ADeviationOfTheNonlinearLoopDecaysAtThePredictedRate) {
    // An unstable nonlinear plant (the ball falls or sticks) under its linearising law, at 20 kHz.
    expect_decay_at_the_predicted_rate("levitated_ball.toml", "lift", 0, 4000, 1e-5);
    // A PID with its integral and its filtered derivative (the law's own discretisation), at 1 kHz.
    expect_decay_at_the_predicted_rate("dc_motor_speed.toml", "speed_pid", 1e-3, 1500, 1e-3);
}

// |S(e^{jwT})| at the plant input from the nonlinear loop: a disturbance
// d_k = A sin(w k T) added to the applied input, after the transient the
// first Fourier coefficients of the applied input (v + d) and of d over
// whole cycles.
double measured_sensitivity(Checked& c, int samples_per_cycle, double amplitude, int settle, int cycles) {
    NonlinearLoop run(c.c.model, *c.loop, c.check, 2);
    const double w = 2 * M_PI / samples_per_cycle;
    std::complex<double> in = 0, out = 0;
    for (int k = 0; k < settle + cycles * samples_per_cycle; ++k) {
        const double d = amplitude * std::sin(w * k);
        run.period({d});
        if (k < settle) continue;
        const std::complex<double> e = std::polar(1.0, -w * k);
        in += d * e;
        out += (run.applied()[0] - c.check.u[0]) * e;
    }
    return std::abs(out / in);
}

// Laws sampled at their own `period` (a few hundred periods settle them):
// at a low frequency, near the peak of |S| and near the Nyquist frequency.
void expect_sensitivity_of_the_nonlinear_loop(Checked c, const std::string& spec, const std::string& law, double amplitude, int settle) {
    ASSERT_TRUE(c.check.checked) << c.check.why_not;
    ASSERT_TRUE(c.check.stable);
    const check::ComposedLoop composed = check::compose(c.check.loop);
    const int near_peak = static_cast<int>(std::lround(2 * M_PI / (c.check.input_peak.omega * c.check.period)));
    for (const int samples : {200, near_peak, 3}) {
        const double w = 2 * M_PI / (samples * c.check.period);
        const double predicted = std::abs(check::input_sensitivity(composed, c.check.period, w)(0, 0));
        const double measured = measured_sensitivity(c, samples, amplitude, settle, 4);
        EXPECT_TRUE(close(measured, predicted, 1e-3)) << spec << " " << law << ": " << samples << " samples a cycle ("
                                                      << w / (2 * M_PI) << " Hz)";
    }
}

TEST(Loop, TheSensitivityIsTheNonlinearLoopsFrequencyResponse) {
    expect_sensitivity_of_the_nonlinear_loop(checked("cart_pole_lqr.toml", "lqr_sampled", 0), "cart_pole_lqr", "lqr_sampled", 1e-2,
                                             1500);  // 100 Hz, peak near 7 Hz
    expect_sensitivity_of_the_nonlinear_loop(checked("tora_lqr.toml", "place_sampled", 0), "tora_lqr", "place_sampled", 1e-2,
                                             600);  // 20 Hz, peak near 1.6 Hz
}

// The cart-pole's sampled LQR on an EKF's estimate from the cart's position
// alone: the check puts the observer's update() in the loop, whose |S| is the
// nonlinear loop's, observer included. (Doyle's LQG example in a cart: the
// state feedback's margins, |S| <= 1.25, are gone: |S| peaks above 100.)
const Compiled& estimated_cart_pole() {
    static const Compiled c = [] {
        std::ifstream in(test::spec_path("cart_pole_lqr.toml"));
        std::stringstream text;
        text << in.rdbuf()
             << "\n[[observer]]\nname = \"ekf\"\nmethod = \"ekf\"\nmeasurements = [\"y\"]\n"
                "q = [1e-6, 1e-2, 1e-6, 1e-2]\nr = [1e-6]\np0 = [1e-4, 1e-2, 1e-4, 1e-2]\n"
                "\n[[controller]]\nname = \"lqr_estimated\"\nmethod = \"lqr\"\nq = [1, 1, 10, 1]\nr = [0.1]\nperiod = 0.01\n"
                "estimator = \"ekf\"\n";
        return compile_model(parse_spec(text.str(), "cart_pole_estimated.toml"));
    }();
    return c;
}

TEST(Loop, AnEstimatorIsInTheLoopAndTheNonlinearLoopAgrees) {
    const Compiled& c = estimated_cart_pole();
    Checked state_feedback = checked_in(c, "lqr_sampled", 0), estimated = checked_in(c, "lqr_estimated", 0);
    ASSERT_TRUE(estimated.check.checked) << estimated.check.why_not;
    EXPECT_EQ(estimated.check.estimator, "ekf");
    ASSERT_TRUE(estimated.check.stable);
    ASSERT_TRUE(estimated.check.loop.estimator.has_value());
    // The state-feedback loop's (plant and delay), the four estimates the measurement moves (not the
    // covariance), and the input of the period before.
    EXPECT_EQ(estimated.check.eigenvalues.size(), state_feedback.check.eigenvalues.size() + 4 + 1);
    EXPECT_GT(estimated.check.input_peak.value, 10 * state_feedback.check.input_peak.value);
    expect_sensitivity_of_the_nonlinear_loop(std::move(estimated), "cart_pole_estimated", "lqr_estimated", 1e-4, 2000);
}

}  // namespace
}  // namespace ctrlgen
