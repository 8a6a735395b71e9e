// The loop the firmware runs, simulated: a generated plant (model.hpp's
// rate(), integrated by RK4 in substeps), sampled every period T; the
// controller's call on this sample; its input acting from the next sample on
// (one sample of delay) and held over the period (zero-order hold); sensor
// noise of a stated standard deviation on each measurement. Shared by the
// observer tests.
#pragma once

#include <cmath>
#include <functional>
#include <random>
#include <vector>

namespace observer_loop {

struct Trace {
    std::vector<double> t;
    std::vector<std::vector<double>> x, estimate, u;
    bool finite = true;
};

// Settling time of state `i`: the last time |x_i - target| was above `band`
// (0 when never; -1 when it is above at the end).
inline double settling_time(const Trace& trace, size_t i, double band, double target = 0) {
    double last = 0;
    for (size_t k = 0; k < trace.t.size(); ++k)
        if (std::abs(trace.x[k][i] - target) > band) last = trace.t[k];
    return !trace.t.empty() && std::abs(trace.x.back()[i] - target) > band ? -1 : last;
}

// Largest |x_i - estimate_i| from time `from` on.
inline double estimate_error(const Trace& trace, size_t i, double from) {
    double worst = 0;
    for (size_t k = 0; k < trace.t.size(); ++k)
        if (trace.t[k] >= from) worst = std::max(worst, std::abs(trace.x[k][i] - trace.estimate[k][i]));
    return worst;
}

// X, U: the model's StateVector/InputVector<double>. rate(x, u) -> X;
// measure(x) -> vector of the measurements; call(y) -> {u, estimate} of
// this sample. `delay`: samples before the input acts (1: the next sample).
template <typename X, typename U, typename Rate, typename Measure, typename Call>
Trace run(X x, double T, double t_end, int substeps, int delay, double noise, unsigned seed, const Rate& rate,
          const Measure& measure, const Call& call) {
    Trace trace;
    std::mt19937 generator(seed);
    std::normal_distribution<double> sensor(0.0, 1.0);
    U acting{};
    const long samples = static_cast<long>(std::llround(t_end / T));
    for (long k = 0; k < samples; ++k) {
        auto y = measure(x);
        for (int j = 0; j < y.size(); ++j) y[j] += noise * sensor(generator);
        const auto [u, estimate] = call(y);
        if (delay == 0) acting = u;
        trace.t.push_back(static_cast<double>(k) * T);
        std::vector<double> xs, es, us;
        for (int i = 0; i < x.size(); ++i) xs.push_back(x[i]), es.push_back(estimate[i]);
        for (int i = 0; i < u.size(); ++i) us.push_back(u[i]);
        trace.x.push_back(xs), trace.estimate.push_back(es), trace.u.push_back(us);
        const double h = T / substeps;
        for (int s = 0; s < substeps; ++s) {
            const X k1 = rate(x, acting);
            X m = x;
            for (int i = 0; i < x.size(); ++i) m[i] = x[i] + h / 2 * k1[i];
            const X k2 = rate(m, acting);
            for (int i = 0; i < x.size(); ++i) m[i] = x[i] + h / 2 * k2[i];
            const X k3 = rate(m, acting);
            for (int i = 0; i < x.size(); ++i) m[i] = x[i] + h * k3[i];
            const X k4 = rate(m, acting);
            for (int i = 0; i < x.size(); ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
        }
        for (int i = 0; i < x.size(); ++i) trace.finite = trace.finite && std::isfinite(x[i]);
        if (!trace.finite) break;
        if (delay == 1) acting = u;
    }
    return trace;
}

}  // namespace observer_loop
