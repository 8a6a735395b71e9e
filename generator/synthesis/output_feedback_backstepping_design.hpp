// The pieces of output_feedback_backstepping (output_feedback_backstepping.cpp)
// that its files share: what the method finds about the plant (the coils,
// their pairs, the rotor's linear part, the loops) and the allocation of the
// requested forces to the coils. Private to the method: no other stage or
// method includes it.
#pragma once

#include "spec/model.hpp"
#include "symbolic/numeric_form.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/law.hpp"
#include "synthesis/linear_controller.hpp"

#include <Eigen/Dense>
#include <ginac/ginac.h>

#include <random>
#include <string>
#include <utility>
#include <vector>

namespace ctrlgen::voltage_backstepping {

using GiNaC::ex;
using GiNaC::lst;
using GiNaC::matrix;

// A coil: the input that drives it, its current (a state) and the output
// that measures it; L = 1/g; its force alpha (xi + bias)^2 along `direction`
// (one entry per force, the first nonzero one 1).
struct Coil {
    size_t input = 0, state = 0, output = 0;
    ex inductance, alpha, bias;
    std::vector<ex> direction;
};

// Two coils pulling along the same direction in opposite senses: `plus`
// (alpha > 0) and `minus`. Their pair force p = alpha+ (xi+ + b+)^2 +
// alpha- (xi- + b-)^2; the forces are F = sum over pairs direction p.
struct Pair {
    size_t plus = 0, minus = 0;
};

inline double value(const ex& e, const lst& point) { return value_at(e, point); }

// A number of the design (A, B, P B_c) to 12 significant digits: the
// Lyapunov solve may differ in the last bits between builds, and the
// generated code must not.
double rounded(double v);

// The states an expression depends on, by index.
std::vector<size_t> states_in(const Model& model, const ex& e);

ex dot(const std::vector<ex>& a, const std::vector<ex>& b);


// The paper's letters, as the code below uses them:
//   xi_m      coil m's current minus its bias (a state); xi*_m its desired value; e_m = xi_m - xi*_m
//   L_m       coil m's inductance, 1/g_m; alpha_m, b_m its force alpha (xi + b)^2 (b: the bias)
//   F, F*     the forces on the rotor (outputs of the model); F* = K(s) y the requested ones
//   D, p, p*  the pairs' directions in the forces, the pair forces p, p* = D^-1 F*
//   s         a pair's switching function: which coil is above the bias
//   zeta      the rotor's states and the K(s) filters' states; A_c, B_c, P: the closed linear
//             loop (19) and its Lyapunov matrix (20)
//   q = q_a + q_b  what multiplies the unmeasured velocities in dV/dt, absorbed by completing
//             the square; w (Theorem 1): the velocity part of L xi*'
//   c_m       the current-error gains of (30)

// A force loop of the spec: the force (an output), the position K reads, the
// range of that position the allocation is checked over.
struct LoopSpec {
    size_t force_output = 0, position_output = 0, position_state = 0;
    double low = 0, high = 0;
    const Value* where = nullptr;
    LinearController K;
};

// What the phases below find about the plant, in the order they find it.
struct Design {
    const Model& model;
    const ControllerKeys& keys;
    lst parameters;                 // the values the design numbers are taken at
    std::string design_text;        // `design = {...}`, for the report
    lst no_disturbance;
    std::vector<Coil> coils;
    std::vector<bool> is_coil;      // per state
    std::vector<size_t> rotor;      // the states that are not coil currents
    lst coils_at_zero;
    std::vector<LoopSpec> loops;
    std::vector<ex> F;              // the forces, one per loop
    size_t nf = 0, nc = 0, nr = 0;  // forces, coils, rotor states
    lst centre;                     // the parameters, the rotor at 0
    std::vector<Pair> pairs;
    matrix D_inverse;
    std::mt19937 random{20261214};
    double force_scale = 0;         // the bias force of one coil: what F* is sampled against
    Eigen::MatrixXd A, B;           // dx/dt = A x + B F for the rotor
    // The parameters A and B depend on (by index into model.parameters), with
    // which of the two: their values are in the design's numbers, not read by the law.
    std::vector<std::pair<size_t, std::string>> design_time;
    RotorLoop loop;                 // the linear loops closed, P

    Design(const Model& m, const ControllerKeys& k) : model(m), keys(k), is_coil(m.states.size(), false) {}
    double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(random); }
    // A random state: positions in the loops' ranges, currents around the bias.
    lst random_point() {
        lst point = parameters;
        for (size_t i = 0; i < model.states.size(); ++i) {
            double x = uniform(-1, 1);
            if (is_coil[i]) {
                for (const Coil& c : coils)
                    if (c.state == i) x = uniform(-0.9, 5) * std::abs(value(c.bias, parameters));
            } else {
                for (const LoopSpec& l : loops)
                    if (l.position_state == i) x = uniform(l.low, l.high);
            }
            point.append(model.states[i].symbol == x);
        }
        return point;
    }
};


// The current allocation: pair forces requested, p* = D^-1 F*, and each
// pair's switching function s = p* - (p* on the switching surface).
struct Allocation {
    std::string switching = "bias";                  // the surface: both coils at the bias, or the paper's f* = 0
    std::vector<ex> pair_star, pair_bias, switch_value;
};

// The plant, phase by phase (output_feedback_backstepping_plant.cpp): the
// design point, the coils, the spec's loops, the coils' forces, their
// pairs, the rotor's linear part and the linear loops closed around it.
void read_design_point(Design& d);
void find_coils(Design& d);
void read_loops(Design& d);
void coil_forces(Design& d);
void find_pairs(Design& d);
void rotor_linear_part(Design& d);

// The two branches of a pair at a requested pair force: the active coil
// above the bias, the other at it.
ex branch(const std::vector<Coil>& coils, const Pair& pair, bool plus_active, const ex& p_star);

// The allocation of the requested forces F* to the pairs, checked at random
// positions (output_feedback_backstepping_plant.cpp).
Allocation allocate(Design& d, const std::vector<ex>& force_star);

// The report: the coils found, the loops' design, the allocation, dV/dt.
void report(Law& law, const Design& d, const Allocation& allocated);

}  // namespace ctrlgen::voltage_backstepping

namespace ctrlgen::voltage_backstepping {

// What the law measures: the loops' positions and the coils' currents (the
// model's outputs, in its order: law.measurements), each measured state in
// the measurements, and the states it does not measure (the rotor's velocities).
struct Measured {
    std::vector<size_t> outputs;     // indices into model.outputs, sorted
    lst states;                      // measured state == expression in the measurement symbols
    std::vector<size_t> unmeasured;  // state indices
};

// The linear loops in the law: zeta (the rotor's states, then the K(s)
// states), the K(s) states' rates and the requested forces F* = K(s) y.
struct LinearLoops {
    std::vector<ex> zeta, k_rate, force_star;
};

// The allocation's signals: F*, the switching functions (as signals and in
// the measurements), the desired currents and their square roots' arguments,
// and one root per pair whose coils share the bias (0 where they do not).
struct AllocationSignals {
    std::vector<ex> f_star, s, s_expression, xi_star, xi_star_argument, pair_root;
};

// The pieces of dV/dt per coil, in the states (velocities included): e, the
// measured drive h, the dissipation kept (-R), the coefficients of each zeta
// entry in q_a and q_b, and those of the coil's own terms, its drive, dL/dt
// and L dxi*/dt; and sum e q_a, sum e q_b per zeta entry.
struct CoilTerms {
    std::vector<ex> e, h, h_drive, dissipation;
    std::vector<std::vector<ex>> qa, qb, drive_velocity, inductance_velocity, coil_velocity, star_velocity;
    std::vector<ex> A_part, B_part;
};

// P B_c (zeta entries x forces), each entry rounded (noise below 1e-12 of its column is 0).
using PBcMatrix = std::vector<std::vector<double>>;

// A signal of the law, by its symbol.
ex add_signal(Law& law, const std::string& name, const ex& e, const std::string& doc);

// d/dt of e along the closed loop, e a function of the plant's and the law's states.
ex time_derivative(const Design& d, const Law& law, const std::vector<ex>& k_rate, const ex& e);

// The voltages as firmware computes them, from the law's named quantities
// (output_feedback_backstepping_voltages.cpp).
std::vector<ex> firmware_voltages(const Design& d, Law& law, const Measured& measured, const LinearLoops& linear,
                                  const AllocationSignals& allocation, const CoilTerms& terms, const std::vector<ex>& gain,
                                  const PBcMatrix& PBc);

}  // namespace ctrlgen::voltage_backstepping
