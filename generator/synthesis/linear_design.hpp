// What the linear designs at an equilibrium (methods `lqr` and
// `pole_placement`) share: the equilibrium (x*, u*) from the spec's
// [operating_point] and the equilibrium search (analysis/equilibrium.hpp),
// the plant linearised there, A = d rate/dx, B = g(x*), its exact
// zero-order-hold discretisation for a `period` (the exponential of
// [[A, B], [0, 0]] T, the same blocks the generated prepare() computes for
// linear controller states), the controllability test that names the modes
// no input reaches, the set-point map for `tracking`, and the law
//     u = u* - K (x - x*) + N (r - y*),   N = Nu + K Nx,
// (the set point x* + Nx (r - y*), u* + Nu (r - y*) of the linearisation for
// the reference r of the tracked outputs), with K, x*, u*, N, y* as Gains
// fields and the closed loop's eigenvalues in the report.
#pragma once

#include "analysis/equilibrium.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/law.hpp"

#include <Eigen/Dense>

#include <complex>
#include <string>
#include <vector>

namespace ctrlgen {

// The keys every linear design reads beside its own.
inline const std::vector<std::string> kLinearDesignKeys = {"period", "tracking", "outputs"};

struct LinearPlant {
    Equilibrium at;             // x*, u*
    Eigen::MatrixXd A, B;       // the continuous linearisation at (x*, u*)
    double period = 0;          // `period`: 0 for a continuous design
    Eigen::MatrixXd Ad, Bd;     // the pair designed on: the exact discretisation for `period`, else A, B
    std::vector<size_t> tracked;  // `tracking = true`: the outputs (keys.outputs()); empty otherwise
    Eigen::MatrixXd C;          // their Jacobian at x*
    std::vector<double> y;      // their values at x*
    bool discrete() const { return period > 0; }
};

// The equilibrium, the linearisation, `period` and `tracking`; refuses an
// equilibrium that is not found and a linearisation without a value there.
LinearPlant linear_plant(const ControllerKeys& keys);

// (A, B) = exp([[A, B], [0, 0]] T) blocks: the exact zero-order hold.
void zero_order_hold(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double period, Eigen::MatrixXd& Ad, Eigen::MatrixXd& Bd);

// True for an eigenvalue of the design pair that is not asymptotically
// stable: Re >= 0 (continuous) or |z| >= 1 (discrete).
bool not_stable(const LinearPlant& plant, std::complex<double> eigenvalue);

// "eigenvalue 3.13 (along 0.71 theta + 0.71 omega)": a mode named by its
// eigenvalue and its direction in the spec's states.
std::string mode_text(const Model& model, std::complex<double> eigenvalue, const Eigen::VectorXcd& direction);

// Refuses the modes of the design pair no input reaches (Hautus test
// rank [A - lambda I, B] < n, on the rank of the controllability matrix as
// analyze computes it): all of them when `every_mode`, else those not stable
// (stabilisability). Names each, the remedy, and the key `what` needs it for.
void require_controllable(const ControllerKeys& keys, const LinearPlant& plant, bool every_mode, const std::string& what);

// The law u = u* - K (x - x*) (+ N (r - y*) with tracking) for K (inputs x
// states), the report (the equilibrium, A, B, the design's `summary` and
// K) and the closed loop's eigenvalues at the equilibrium.
Law linear_law(const ControllerKeys& keys, const LinearPlant& plant, const Eigen::MatrixXd& K, const std::string& doc,
               const std::string& summary);

// "a, b, c": numbers as the report prints them (6 digits, the same in every run).
std::string numbers_text(const Eigen::MatrixXd& M);
std::string complex_text(std::complex<double> z);

}  // namespace ctrlgen
