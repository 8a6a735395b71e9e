// closed_loops DIR: the C++ closed loops ctrlgen.simulate is checked against
// (tests/python/test_closed_loops.py), as tests/test_closed_loop.cpp and
// tests/test_examples.cpp run them (their initial states, references, periods
// and the ball's support: tests/closed_loop_setups.hpp), integrated finely
// enough that the integrator's error is below the 1e-9 the comparison asks:
//   sampled     step() once per period on the sample's state, the input held,
//               the plant by 100 RK4 steps a period;
//   continuous  the law in the rate, RK4 at a step far below the loop's time scales.
// Each file has one row per sample: t, x..., u... as raw doubles.
#include "amb_flux3/fl.hpp"
#include "amb_flux3/model.hpp"
#include "closed_loop_setups.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

using namespace ctrlgen::test::setups;

struct Rows {
    explicit Rows(const std::string& path) : file(std::fopen(path.c_str(), "wb")) {
        if (!file) std::perror(path.c_str()), std::exit(1);
    }
    ~Rows() { std::fclose(file); }
    Rows(const Rows&) = delete;
    Rows& operator=(const Rows&) = delete;
    template <class X, class U>
    void put(double t, const X& x, const U& u) {
        std::fwrite(&t, sizeof t, 1, file);
        std::fwrite(x.data, sizeof(double), static_cast<size_t>(X::size()), file);
        std::fwrite(u.data, sizeof(double), static_cast<size_t>(U::size()), file);
    }
    std::FILE* file;
};

// The plant over one period with u held: `substeps` RK4 steps of rate(x, u).
template <class X, class U, class Rate>
X hold(X x, const U& u, double period, int substeps, const Rate& rate) {
    const double h = period / substeps;
    for (int i = 0; i < substeps; ++i) x = ctrlgen::rk4_step([&](double, const X& s) { return rate(s, u); }, 0.0, x, h);
    return x;
}

void flux3(const std::string& dir) {
    namespace law = amb_flux3::fl;
    const amb_flux3::Params<double> p{};
    const law::Gains<double> c{};
    const amb_flux3::StateVector<double> start{{250e-6, 0, 1e-6}};  // the paper's initial condition
    const auto rate = [&](const amb_flux3::StateVector<double>& s, const amb_flux3::InputVector<double>& u) {
        return amb_flux3::rate(p, s, u, amb_flux3::DisturbanceVector<double>{});
    };
    {
        Rows rows(dir + "/flux3_sampled.bin");
        const double period = 5e-5;  // 20 kHz
        law::Memory memory{};
        auto x = start;
        for (int k = 0; k < 400; ++k) {
            const auto out = law::step(p, c, x, memory, period);
            rows.put(k * period, x, out.u);
            x = hold(x, out.u, period, 100, rate);
        }
    }
    Rows rows(dir + "/flux3_continuous.bin");
    const double h = 1e-7;
    auto x = start;
    for (int k = 0; k <= 200000; ++k) {
        if (k % 1000 == 0) rows.put(k * h, x, law::control(p, c, x).u);
        x = ctrlgen::rk4_step([&](double, const amb_flux3::StateVector<double>& s) { return rate(s, law::control(p, c, s).u); },
                              k * h, x, h);
    }
}

void arm(const std::string& dir) {
    const two_link_arm::Params<double> p{};
    const arm_law::Gains<double> c{};
    const auto rate = [&](const two_link_arm::StateVector<double>& s, const two_link_arm::InputVector<double>& u) {
        return two_link_arm::rate(p, s, u, two_link_arm::DisturbanceVector<double>{});
    };
    {
        Rows rows(dir + "/arm_continuous.bin");
        const double h = 1e-5;
        auto x = kArmStart;
        for (int k = 0; k <= 100000; ++k) {
            if (k % 1000 == 0) rows.put(k * h, x, arm_law::control(p, c, x, arm_reference(k * h)).u);
            x = ctrlgen::rk4_step([&](double t, const two_link_arm::StateVector<double>& s) {
                return rate(s, arm_law::control(p, c, s, arm_reference(t)).u);
            }, k * h, x, h);
        }
    }
    Rows rows(dir + "/arm_sampled.bin");
    const double period = 1e-3;
    arm_law::Memory memory{};
    auto x = kArmStart;
    for (int k = 0; k < 500; ++k) {
        const auto out = arm_law::step(p, c, x, arm_reference(k * period), memory, period);
        rows.put(k * period, x, out.u);
        x = hold(x, out.u, period, 100, rate);
    }
}

void ball(const std::string& dir) {
    const levitated_ball::Params<double> p{};
    const ball_law::Gains<double> c{};
    Rows rows(dir + "/ball_sampled.bin");
    const double period = 1e-4;
    ball_law::Memory memory{};
    BallState x{{kRest, 0, 0}};
    const auto rate = [&](const BallState& s, const levitated_ball::InputVector<double>& u) { return ball_rate(p, s, u); };
    for (int k = 0; k < 2000; ++k) {
        const auto out = ball_law::step(p, c, x, lift_reference(k * period), memory, period);
        rows.put(k * period, x, out.u);
        x = hold(x, out.u, period, 100, rate);
        if (x[0] > kRest) x[0] = kRest, x[1] = std::min(x[1], 0.0);  // the support stops the ball
    }
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) return std::fprintf(stderr, "usage: closed_loops DIR\n"), 2;
    flux3(argv[1]);
    arm(argv[1]);
    ball(argv[1]);
    return 0;
}
