// The loop the firmware runs, checked at the operating point: the plant
// discretised exactly by a zero-order hold, the law as its lowered step()
// computes it (its own discretisation of controller states included), an
// estimator when there is one, and one sample of delay (u_k computed from
// y_k is applied over [t_{k+1}, t_{k+2}]), linearised at the equilibrium the
// closed loop holds, at the control period. From the composed discrete loop:
// the closed-loop eigenvalues, the gain, phase and delay margins with the
// loop broken at each plant input in turn (the others closed), and the peak
// of the sensitivity function S = (I + L)^-1 at the plant input (and at the
// sensors), the figure ISO 14839-3 grades magnetic bearings by.
//
// This stage reads lowered programs (lower/), so it comes after lowering;
// emit/report.cpp and cli/analysis_view.cpp print what it finds.
// docs/architecture.md, "check/", says what it decides and how.
#pragma once

#include "lower/interpreter.hpp"
#include "lower/program.hpp"
#include "spec/model.hpp"
#include "synthesis/law.hpp"
#include "synthesis/observer.hpp"

#include <Eigen/Dense>

#include <complex>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace ctrlgen::check {

// 20 kHz: the control period of a law whose spec names none.
inline constexpr double kDefaultPeriod = 5e-5;

// The period a law runs at: a linear design's `period`, else kDefaultPeriod.
double control_period(const Law& law);

// The law as the firmware runs it: the lowered step() of the law's module
// (lower_law() of the law as it is printed) run by the interpreter in double
// at the period, with the spec's parameters and the law's default gains.
class FirmwareLaw {
public:
    // `printed`: printed_law(model, law) of pipeline.hpp, the law every backend prints.
    // `model_module`: lower_model(model), lowered once for all the laws and
    // observers of a spec (null: lowered here).
    FirmwareLaw(const Model& model, const Law& printed, double period, std::shared_ptr<const lower::Module> model_module = nullptr);
    FirmwareLaw(const FirmwareLaw&) = delete;  // the interpreters refer to the modules

    size_t measurements() const { return measured_.size(); }
    size_t law_states() const { return law_.states.size(); }
    size_t inputs() const { return model_.inputs.size(); }
    double period() const { return period_; }
    const Law& law() const { return law_; }
    const std::shared_ptr<const lower::Module>& model_module() const { return model_module_; }

    // The model's rate at (x, u), no disturbance (the lowered model's rate()).
    std::vector<double> rate(const std::vector<double>& x, const std::vector<double>& u) const;
    // What the law reads at the plant's state x: the states it measures, or
    // the model's outputs (the lowered model's outputs()).
    std::vector<double> measured(const std::vector<double>& x) const;
    // d measured / dx at x, exactly (the law's measurements' Jacobian).
    Eigen::MatrixXd measurement_jacobian(const std::vector<double>& x) const;

    struct Step {
        std::vector<double> u;  // what step() returns
        std::vector<double> z;  // the law's states it leaves in Memory
        std::string mode;
    };
    // One call of step(p, c, y[, r], memory, dt) with the law's states z in
    // memory and the rest of Memory as kept (hold_memory()).
    Step step(const std::vector<double>& y, const std::vector<double>& z) const;
    // Keeps what step() leaves in Memory beside the states (the mode a law
    // with hysteresis remembers, the hold blocks) for the next calls.
    void hold_memory(const std::vector<double>& y, const std::vector<double>& z);
    // The reference of a tracking law: per Law::references, y_d (its
    // derivatives 0): the set point the loop is checked at.
    void set_reference(const std::vector<double>& set_point);
    // As constructed for the period: Memory{} prepared for it, the reference 0.
    void reset(double period);
    std::vector<double> initial_states() const;

private:
    lower::Interpreter<double>::Run run_step(const std::vector<double>& y, const std::vector<double>& z) const;
    const Model& model_;
    const Law& law_;
    double period_;
    std::shared_ptr<const lower::Module> model_module_;
    lower::Module law_module_;
    lower::Interpreter<double> model_program_, law_program_;
    const lower::Function& step_;
    lower::Value<double> params_, gains_, reference_, memory_;
    std::vector<long> measured_;  // per measurement: the state's index, or -1 - the output's index
};

// An estimator as the firmware runs it: the observer's lower_observer()
// module, update(p, c, y, u, memory, dt) run by the interpreter at the
// period, its states (Observer::states) the memory the check varies.
class FirmwareObserver {
public:
    FirmwareObserver(const Model& model, const Observer& observer, double period,
                     std::shared_ptr<const lower::Module> model_module = nullptr);
    FirmwareObserver(const FirmwareObserver&) = delete;
    const Observer& observer() const { return observer_; }
    // The states the check varies: after settle(), those the measurement
    // moves in one update (the estimates, not a covariance). The others are
    // held where settle() left them: at the equilibrium the innovation is 0,
    // so that they do not enter the loop at first order.
    size_t states() const { return varied_.size(); }
    const ObserverState& state(size_t k) const { return observer_.states[varied_[k]]; }
    // The memory update() tends to at (y, u), then which states are varied:
    // kNewtonAfter periods, every state advancing, then Newton's method on
    // its fixed point (fixed_point()); where that finds none, update() on to
    // `periods` periods in all, or to periods / 5 where update() has a mode
    // that does not decay (no steady state: a covariance growing without
    // bound in a direction the sensors do not see there, whose held value
    // the loop's first order does not read).
    struct Settling {
        bool steady = false;  // at the fixed point
        int periods = 0;      // update()s run (not counting Newton's)
        double radius = 0;    // the largest |eigenvalue| of update()'s Jacobian after kNewtonAfter periods
        // The largest change of a held state: over one period at the fixed point, relative to its size
        // (at least 1e-3); else over the last tenth of the periods, relative to it.
        double change = 0;
    };
    Settling settle(const std::vector<double>& y, const std::vector<double>& u, int periods);
    static constexpr int kNewtonAfter = 100;
    // The measured outputs at x (the lowered model's outputs()) and their Jacobian, exactly.
    std::vector<double> sensed(const std::vector<double>& x) const;
    Eigen::MatrixXd sensor_jacobian(const std::vector<double>& x) const;
    struct Update {
        std::vector<double> estimate;  // of every model state
        std::vector<double> w;         // the states after the update
        std::string mode;
    };
    // u: the input the plant received over the period that ends with y.
    Update update(const std::vector<double>& y, const std::vector<double>& u, const std::vector<double>& w) const;
    std::vector<double> initial_states() const;
    void reset(double period);

private:
    std::vector<double> every_state(const lower::Value<double>& memory) const;
    // The memory after one update() at (y, u) from `memory`.
    lower::Value<double> advanced(const std::vector<double>& y, const std::vector<double>& u, const lower::Value<double>& memory) const;
    std::optional<lower::Value<double>> fixed_point(const std::vector<double>& y, const std::vector<double>& u, double& radius) const;
    const Model& model_;
    const Observer& observer_;
    double period_;
    std::shared_ptr<const lower::Module> model_module_;
    lower::Module module_;
    lower::Interpreter<double> model_program_, program_;
    lower::Value<double> params_, gains_, memory_;
    std::vector<size_t> varied_;
};

// The laws that run together on the plant: the law checked and, where it
// drives only some of the plant's inputs (one law per bearing axis), the
// spec's other laws that drive the others (companions()); an input no law
// drives is held at the equilibrium's value. One controller: its
// measurements, states and inputs are its laws' in order, u in model order.
class FirmwareLoop {
public:
    // The laws (owned by the caller, lowered once for all the checks of a
    // spec) are reset() to the period.
    FirmwareLoop(const Model& model, const std::vector<FirmwareLaw*>& laws, double period);

    double period() const { return period_; }
    size_t law_states() const;
    const std::vector<FirmwareLaw*>& laws() const { return laws_; }
    // The inputs no law drives, held at `held_values()`.
    const std::vector<size_t>& held_inputs() const { return held_; }
    void hold_inputs_at(const std::vector<double>& u);
    // Every tracking law's reference at its outputs' values at x (their derivatives 0).
    void track_outputs_at(const std::vector<double>& x);

    std::vector<double> rate(const std::vector<double>& x, const std::vector<double>& u) const { return laws_[0]->rate(x, u); }
    std::vector<double> measured(const std::vector<double>& x) const;
    Eigen::MatrixXd measurement_jacobian(const std::vector<double>& x) const;
    // Every law's step(): u of every model input, the states, the modes ("a, b").
    FirmwareLaw::Step step(const std::vector<double>& y, const std::vector<double>& z) const;
    void hold_memory(const std::vector<double>& y, const std::vector<double>& z);
    std::vector<double> initial_states() const;
    // "the measurement x1", "the law's state integral" (with the law's name where there are several).
    std::vector<std::string> variable_names() const;

    // A single law on its estimator's estimate (Law::estimator, input_delay 1):
    // then the measurements are the observer's, and the states the law's, the
    // observer's and the input the plant received over the period that ends
    // with the measurement (which step() sets to the u it computes: equal at
    // a fixed point).
    void estimate_with(const FirmwareObserver* observer) { observer_ = observer; }
    const FirmwareObserver* observer() const { return observer_; }

private:
    const FirmwareObserver* observer_ = nullptr;
    // Calls f(law, its slice of y, its slice of z) per law.
    template <typename F>
    void per_law(const std::vector<double>& y, const std::vector<double>& z, F&& f) const;
    const Model& model_;
    double period_;
    std::vector<FirmwareLaw*> laws_;
    std::vector<std::vector<size_t>> inputs_;  // per law: its plant inputs' indices in the model
    std::vector<size_t> held_;
    std::vector<double> held_values_;
};

// The laws that run with laws[which] (indices, itself first): where it
// drives only some inputs, the others of the spec, in spec order, that drive
// inputs none before them drives, those of its method first.
std::vector<size_t> companions(const Model& model, const std::vector<Law>& laws, size_t which);

// An estimator as one more discrete block: from its memory w_{k-1}, the
// sensors' readings y_k and the input the plant received over the period
// that ends with y_k, its memory w_k and the estimate the law reads (the
// law's measurements), linearised: w_k = Ww w + Wy y + Wu u, estimate =
// Xw w + Xy y + Xu u (w, u of the period before).
struct EstimatorBlock {
    Eigen::MatrixXd sensors;          // Cs: dy/dx of what it reads (s x n)
    Eigen::MatrixXd Ww, Wy, Wu;       // e x e, e x s, e x m
    Eigen::MatrixXd Xw, Xy, Xu;       // r x e, r x s, r x m
};

// The loop's pieces linearised at the equilibrium, at the period.
struct LinearLoop {
    double period = 0;
    Eigen::MatrixXd Ad, Bd;           // the plant's exact zero-order hold (n x n, n x m)
    Eigen::MatrixXd C;                // the law's measurements: d y / dx (r x n), without an estimator
    Eigen::MatrixXd Ky, Kz, Zy, Zz;   // step(): du/dy (m x r), du/dz, dz+/dy (q x r), dz+/dz
    std::optional<EstimatorBlock> estimator;
};

// The composed discrete loop, state (x, v, z[, p, w]): the plant's state,
// the input applied over the coming period (computed a period before), the
// law's states, and with an estimator the input applied over the period
// before and the estimator's memory.
struct ComposedLoop {
    Eigen::MatrixXd A;        // xi+ = A xi
    Eigen::MatrixXd B_input;  // a disturbance added to the applied inputs (N x m)
    Eigen::MatrixXd C_input;  // the applied inputs v (m x N)
    Eigen::MatrixXd B_sensor; // a disturbance added to the sensors' readings (N x s)
    Eigen::MatrixXd C_sensor; // the sensors' readings (s x N)
};
ComposedLoop compose(const LinearLoop& loop);

// The input sensitivity S(e^{jwT}) = (I + L)^-1 at the plant input: from a
// disturbance added to the applied inputs to the inputs the plant receives.
Eigen::MatrixXcd input_sensitivity(const ComposedLoop& loop, double period, double omega);
// The output sensitivity at the sensors: from a disturbance added to the
// readings to the readings the law (or the estimator) sees.
Eigen::MatrixXcd sensor_sensitivity(const ComposedLoop& loop, double period, double omega);
// L_j(e^{jwT}) with the loop broken at plant input j, the others closed
// (negative feedback: the loop is critical where L_j = -1).
std::complex<double> loop_gain(const ComposedLoop& loop, size_t input, double period, double omega);

struct InputMargins {
    std::string input;
    // Gain by which the loop may grow (upper, > 1) or shrink (lower, < 1)
    // before it is unstable: 1/|L| at the crossings of the negative real
    // axis; nullopt where L does not cross it there.
    std::optional<double> upper_gain, lower_gain;
    // The least rotation of L, either way, that puts it through -1 at a gain
    // crossover (|L| = 1), in degrees (0 .. 180); nullopt: |L| never 1.
    std::optional<double> phase_margin_deg;
    double crossover = 0;                     // its frequency, rad/s
    // The least delay that does (s): per crossover the lag to -1 over w_c.
    std::optional<double> delay_margin;
};
InputMargins margins(const ComposedLoop& loop, size_t input, double period, const std::vector<double>& grid);

struct Peak {
    double value = 0;  // max over w of the largest singular value
    double omega = 0;  // rad/s
};
Peak sensitivity_peak(const ComposedLoop& loop, double period, const std::vector<double>& grid, bool at_input);

// Frequencies (rad/s) from below the slowest closed-loop mode to the Nyquist
// frequency pi/T, log-spaced, with every mode's frequency inserted.
std::vector<double> frequency_grid(const std::vector<std::complex<double>>& eigenvalues, double period);

// What the check finds for one law.
struct LoopCheck {
    std::string law;
    std::vector<std::string> with;      // the companions checked with it (the laws driving the other inputs)
    std::vector<std::string> held;      // inputs no law drives, held at the equilibrium's values
    std::vector<std::string> notes;     // how the law was linearised where it switches at the equilibrium
    double period = 0;
    bool checked = false;
    std::string why_not;       // when not checked: no equilibrium, not differentiable there (why)
    std::vector<double> x, u, z;  // the equilibrium: plant, inputs, law's states
    std::string estimator;     // the observer checked in the loop (Law::estimator), empty for state feedback
    std::vector<double> w;     // its states at the equilibrium
    std::string at;            // the equilibrium as text
    std::string mode;          // the law's mode there
    LinearLoop loop;
    std::vector<std::complex<double>> eigenvalues;  // z of the composed loop, largest |z| first
    bool stable = false;       // every |z| < 1 - 1e-9
    // Not stable, every |z| < 1 + 1e-9 or in the cluster at 1: modes on the unit circle (an estimate any
    // value holds, a rotor without force at zero bias); `at_one` eigenvalues counted at z = 1.
    bool marginal = false;
    size_t at_one = 0;
    std::vector<InputMargins> margins;   // per plant input
    Peak input_peak, sensor_peak;
    std::string zone;          // ISO 14839-3 of the input peak: A < 3, B < 4, C < 5, D
};

// The check of laws[which] with its companions (the laws as printed:
// printed_law() of pipeline.hpp), at `period` (0: the law's own,
// control_period()). Never throws for a law of a valid spec: what stops it
// is in why_not.
LoopCheck check_loop(const Model& model, const std::vector<Law>& printed, size_t which, double period = 0,
                     const std::vector<Observer>& observers = {});
// The same with the laws lowered already (one FirmwareLaw per law of `printed`).
LoopCheck check_loop(const Model& model, const std::vector<Law>& printed, size_t which, double period,
                     const std::vector<FirmwareLaw*>& lowered, const std::vector<Observer>& observers);
// check_loop() of every law, in order.
// A law with an estimator among `observers` is checked with it in the loop.
std::vector<LoopCheck> check_loops(const Model& model, const std::vector<Law>& printed, const std::vector<Observer>& observers = {});

// |S| over frequency for a Bode plot (tools/sensitivity.sh): per point the
// frequency (Hz) and the largest singular values of S at the plant input
// and at the sensors, `points` log-spaced from the grid's lowest frequency
// to pi/T. Empty for a loop not checked.
struct SensitivityPoint {
    double hz = 0, input = 0, sensors = 0;
};
std::vector<SensitivityPoint> sensitivity_curve(const LoopCheck& check, int points);

// The check as text lines for analyze and derivation.md (one per item).
std::vector<std::string> loop_lines(const Model& model, const LoopCheck& check);
// s = ln(z)/T, "-inf" for z = 0 as text.
std::string continuous_text(std::complex<double> z, double period);
std::string zone_of(double peak);

}  // namespace ctrlgen::check
