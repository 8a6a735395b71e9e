// The linear part of Liu and He's output-feedback design (section 3.1-3.2):
// a linear controller K(s) of the rotor, f* = K(s) y, given in the spec as a
// state space or a transfer function; Lemma 1's condition on its relative
// degree; the closed loop of the rotor d2x/dt2 = f/M with f = f* + f_e,
// zeta' = A_c zeta + b_c f_e (19); the Lyapunov matrix P of (20) and Theorem
// 1's P_bar = P - (M/2) I, lambda = |P_bar b_c|^2, kappa = b_c' P_bar b_c.
// closed_loop() is the same for a rotor of several degrees of freedom under
// decentralised loops (section 4); the method output_feedback_backstepping
// builds on it.
#pragma once

#include "synthesis/keys.hpp"

#include <Eigen/Dense>

namespace ctrlgen {

// dx_k/dt = A x_k + b y, f* = c x_k + d y.
struct LinearController {
    Eigen::MatrixXd A;
    Eigen::VectorXd b;
    Eigen::RowVectorXd c;
    double d = 0;
};

// From a table {A = [[...]], b = [...], c = [...]} (d optional) or
// {numerator = [...], denominator = [...]} (coefficients, highest power
// first; realised in controllable canonical form). Errors name the key.
LinearController read_linear_controller(const ControllerKeys& keys, const Value& table, const std::string& key);

// The relative degree of K(s) = c (sI - A)^-1 b + d: 0 when d != 0, else the
// smallest r with c A^(r-1) b != 0; -1 when K is zero.
int relative_degree(const LinearController& K);

// The solution P of A' P + P A + Q = 0 (A Hurwitz).
Eigen::MatrixXd lyapunov(const Eigen::MatrixXd& A, const Eigen::MatrixXd& Q);

// One loop of a decentralised design: force `force` = K(s) (rotor state `position`).
struct Loop {
    LinearController K;
    Eigen::Index force = 0, position = 0;
    const Value* where = nullptr;  // the loop's table, for errors
};

struct RotorLoop {
    std::vector<Loop> loops;  // as realised: the controllers' states scaled to the rotor's
    Eigen::MatrixXd Ac;   // (19): zeta = [rotor states; the loops' states in order]
    Eigen::MatrixXd Bc;   // zeta' = Ac zeta + Bc f_e
    Eigen::MatrixXd P;    // (20)
    Eigen::VectorXd bc;   // single loop: Bc's column
    Eigen::MatrixXd P_bar;  // single loop of d2y/dt2 = f/M: Theorem 1's constants
    double lambda = 0, kappa = 0;
};

// The rotor dx/dt = A x + B f under f = f* + f_e, f*_k = K_k(s) x_position
// of its loop; every K strictly proper (Lemma 1 with the actuator's relative
// degree 1) and the loop Hurwitz, else a SpecError at the loop's table. The
// controllers' states are rescaled (powers of two, K(s) unchanged) so that
// Ac is balanced with the rotor's states as they are: (20) weighs all states
// alike, and a realisation whose states are 1e-9 of the position would give
// a Lyapunov matrix, and a law, with gains of 1e12.
RotorLoop closed_loop(const ControllerKeys& keys, const std::string& key, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                      const std::vector<Loop>& loops);

// The rotor d2y/dt2 = f/M under f = K y + f_e; K must be strictly proper
// (Lemma 1 with the actuator's relative degree 1) and the loop Hurwitz, else
// a SpecError at `where`.
RotorLoop rotor_loop(const ControllerKeys& keys, const Value& where, const LinearController& K, double M);

}  // namespace ctrlgen
