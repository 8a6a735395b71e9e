#include "analysis/equilibrium.hpp"

#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/stable_hash.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <optional>

namespace ctrlgen {

using namespace GiNaC;

namespace {

constexpr int kStarts = 24;         // after the hint and the origin
constexpr size_t kMaxOthers = 5;    // other equilibria judged beside the chosen one
constexpr int kIterations = 80;
constexpr int kHalvings = 40;
constexpr double kTolerance = 1e-10;  // relative to the size of each equation's terms


// The residual [rate; h - y*] and its Jacobian over z = (x, u), compiled once.
class EquilibriumEquations {
public:
    EquilibriumEquations(const Model& model, const std::vector<ex>& outputs, const std::vector<double>& set_point)
        : model_(model) {
        lst z;
        for (const State& s : model.states) z.append(s.symbol);
        for (const Variable& u : model.inputs) z.append(u.symbol);
        unknowns_ = z.nops();
        matrix F(static_cast<unsigned>(model.states.size() + outputs.size()), 1);
        for (unsigned i = 0; i < model.states.size(); ++i) F(i, 0) = model.rate(i, 0);
        for (size_t k = 0; k < outputs.size(); ++k)
            F(static_cast<unsigned>(model.states.size() + k), 0) = outputs[k] - numeric_of(set_point[k]);
        const matrix J = jacobian(F, z);
        std::vector<ex> expressions;
        for (unsigned i = 0; i < F.rows(); ++i) expressions.push_back(F(i, 0));
        for (unsigned i = 0; i < J.rows(); ++i)
            for (unsigned j = 0; j < J.cols(); ++j) expressions.push_back(J(i, j));
        std::vector<ex> variables(z.begin(), z.end());
        for (const Variable& d : model.disturbances) variables.push_back(d.symbol);
        for (const Parameter& p : model.parameters) variables.push_back(p.symbol);
        equations_ = F.rows();
        form_.emplace(expressions, variables);
        for (size_t i = 0; i < model.disturbances.size(); ++i) fixed_.push_back(0.0);
        for (const Parameter& p : model.parameters) fixed_.push_back(p.value);
    }

    size_t unknowns() const { return unknowns_; }
    size_t equations() const { return equations_; }

    // F and J at z; false where either is not finite (outside the domain).
    bool at(const Eigen::VectorXd& z, Eigen::VectorXd& F, Eigen::MatrixXd& J) const {
        std::vector<double> point(z.data(), z.data() + z.size());
        point.insert(point.end(), fixed_.begin(), fixed_.end());
        const std::vector<double> values = form_->evaluate(point);
        F.resize(static_cast<Eigen::Index>(equations_));
        J.resize(static_cast<Eigen::Index>(equations_), static_cast<Eigen::Index>(unknowns_));
        for (size_t i = 0; i < equations_; ++i) F(static_cast<Eigen::Index>(i)) = values[i];
        for (size_t i = 0; i < equations_; ++i)
            for (size_t j = 0; j < unknowns_; ++j)
                J(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = values[equations_ + i * unknowns_ + j];
        return F.allFinite() && J.allFinite();
    }
    bool residual(const Eigen::VectorXd& z, Eigen::VectorXd& F) const {
        Eigen::MatrixXd J;
        at(z, F, J);
        return F.allFinite();
    }

private:
    const Model& model_;
    size_t unknowns_ = 0, equations_ = 0;
    std::optional<NumericForm> form_;
    std::vector<double> fixed_;
};

// Each equation's tolerance: kTolerance times the size of its terms (its
// value at the start and |J_ij z_j|), so that units of any size converge.
Eigen::VectorXd tolerances(const Eigen::VectorXd& F0, const Eigen::MatrixXd& J, const Eigen::VectorXd& z) {
    Eigen::VectorXd t = F0.cwiseAbs() + J.cwiseAbs() * z.cwiseAbs();
    for (Eigen::Index i = 0; i < t.size(); ++i) t(i) = kTolerance * t(i) + 1e-300;
    return t;
}

bool within(const Eigen::VectorXd& F, const Eigen::VectorXd& tolerance) {
    for (Eigen::Index i = 0; i < F.size(); ++i)
        if (std::fabs(F(i)) > tolerance(i)) return false;
    return true;
}

// Damped Gauss-Newton from z0; the solution, or nothing. Converged when every
// equation is within its tolerance, or when the (row-equilibrated) residual
// fell below 1e-13 of the start's: an equation x2 = 0 converges to x2 = 1e-30,
// never to a tolerance relative to x2. A point running off beyond 1e15 (an
// equilibrium "at infinity", x2 u = -1 with u -> 0) has none near it.
std::optional<Eigen::VectorXd> solve_from(const EquilibriumEquations& eq, Eigen::VectorXd z, double smallest) {
    Eigen::VectorXd F, F_new;
    Eigen::MatrixXd J;
    if (!eq.residual(z, F)) return std::nullopt;
    if (F.isZero(0.0)) return z;
    if (!eq.at(z, F, J)) return std::nullopt;
    const Eigen::VectorXd F0 = F;
    for (int iteration = 0; iteration < kIterations; ++iteration) {
        // Rows equilibrated, so that equations in different units weigh alike.
        Eigen::VectorXd w = J.rowwise().norm();
        for (Eigen::Index i = 0; i < w.size(); ++i) w(i) = w(i) > 0 ? 1 / w(i) : 1;
        const Eigen::VectorXd step = (w.asDiagonal() * J).completeOrthogonalDecomposition().solve(-(w.asDiagonal() * F));
        if (!step.allFinite()) return std::nullopt;
        const double merit = (w.asDiagonal() * F).stableNorm();
        // A small residual is not enough: at a multiple root (x2^3 = 0) it is
        // 1e-12 while x2 is still 1e-4. The step must have stopped too.
        const bool settled = step.cwiseAbs().maxCoeff() <= 1e-9 * std::max(z.cwiseAbs().maxCoeff(), smallest);
        if (settled && (within(F, tolerances(F0, J, z)) || merit <= 1e-13 * (w.asDiagonal() * F0).stableNorm())) return z;
        double lambda = 1;
        bool improved = false;
        for (int h = 0; h < kHalvings && !improved; ++h, lambda /= 2) {
            const Eigen::VectorXd trial = z + lambda * step;
            if (eq.residual(trial, F_new) && (w.asDiagonal() * F_new).stableNorm() < merit) {
                z = trial;
                improved = true;
            }
        }
        if (!improved || z.cwiseAbs().maxCoeff() > 1e15) return std::nullopt;
        if (!eq.at(z, F, J)) return std::nullopt;
    }
    return std::nullopt;
}

// Entries below 1e-13 of the point's largest are rounding: 0, where the
// residual stays as small (so that an equilibrium on x3 = 0 is on it).
Eigen::VectorXd snapped(const EquilibriumEquations& eq, const Eigen::VectorXd& z) {
    Eigen::VectorXd s = z;
    const double size = z.cwiseAbs().maxCoeff();
    for (Eigen::Index i = 0; i < s.size(); ++i)
        if (std::fabs(s(i)) < 1e-13 * size) s(i) = 0;
    Eigen::VectorXd F, F_s;
    Eigen::MatrixXd J;
    if (!eq.at(z, F, J) || !eq.residual(s, F_s)) return z;
    return within(F_s, tolerances(F, J, z) + F.cwiseAbs()) ? s : z;
}

// 12 significant digits: the search's last bits follow the evaluation order of
// the terms, which follows GiNaC's term order; what is kept and printed must not.
Eigen::VectorXd rounded(Eigen::VectorXd z) {
    for (Eigen::Index i = 0; i < z.size(); ++i) z(i) = round_to_digits(z(i), 12);
    return z;
}

struct Start {
    Eigen::VectorXd z;
    std::string how;
};

std::vector<Start> starts(const Model& model) {
    const size_t n = model.states.size(), m = model.inputs.size();
    std::vector<Start> out;
    Eigen::VectorXd origin = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n + m));
    if (model.operating_point.given()) {
        Eigen::VectorXd hint = origin;
        for (const auto& [i, v] : model.operating_point.states) hint(static_cast<Eigen::Index>(i)) = v;
        for (const auto& [j, v] : model.operating_point.inputs) hint(static_cast<Eigen::Index>(n + j)) = v;
        // Its line, not the file's path: generated reports must not depend on where the spec lies.
        out.push_back({hint, "the spec's [operating_point] (line " + std::to_string(model.operating_point.where.line) + ")"});
    }
    out.push_back({origin, "the origin"});
    double low = 0, high = 0;
    bool any = false;
    for (const Parameter& p : model.parameters)
        if (p.value != 0) {
            const double decade = std::log10(std::fabs(p.value));
            low = any ? std::min(low, decade) : decade;
            high = any ? std::max(high, decade) : decade;
            any = true;
        }
    low = std::clamp(std::floor(any ? low : -2.0), -6.0, 6.0);
    high = std::clamp(std::ceil(any ? high : 2.0), -6.0, 6.0);
    std::vector<std::string> names;
    for (const State& s : model.states) names.push_back(s.name);
    for (const Variable& u : model.inputs) names.push_back(u.name);
    for (int k = 0; k < kStarts; ++k) {
        Eigen::VectorXd z(static_cast<Eigen::Index>(n + m));
        for (size_t i = 0; i < names.size(); ++i) {
            const std::uint64_t h = stable_hash(names[i] + "@" + std::to_string(k));
            const double fraction = static_cast<double>(h & 0xFFFFFFFFu) / 4294967296.0;
            const double magnitude = std::pow(10.0, low + (high - low) * fraction);
            const bool negative = k >= kStarts / 2 && ((h >> 40) & 1);
            z(static_cast<Eigen::Index>(i)) = negative ? -magnitude : magnitude;
        }
        out.push_back({z, "a search from starts spread over the parameters' scales"});
    }
    return out;
}

// One equilibrium met twice: equal to 1e-6 of their size, or of the smallest
// magnitude the starts take (the parameters' smallest decade), whichever is
// larger; a search that stops at x3 = 1e-11 has found x3 = 0.
bool same_point(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double smallest) {
    const double scale = std::max({smallest, a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff()});
    return (a - b).cwiseAbs().maxCoeff() <= 1e-6 * scale;
}

// 10^(the parameters' smallest decade, at most 1e-6 .. 1e6; 1e-2 without parameters).
double smallest_magnitude(const Model& model) {
    double low = 0;
    bool any = false;
    for (const Parameter& p : model.parameters)
        if (p.value != 0) {
            low = any ? std::min(low, std::log10(std::fabs(p.value))) : std::log10(std::fabs(p.value));
            any = true;
        }
    return std::pow(10.0, std::clamp(std::floor(any ? low : -2.0), -6.0, 6.0));
}

}  // namespace

Equilibrium find_equilibrium(const Model& model, const std::vector<ex>& outputs, const std::vector<double>& set_point,
                             bool every_start) {
    Equilibrium e;
    const size_t n = model.states.size();
    std::optional<EquilibriumEquations> eq;
    try {
        eq.emplace(model, outputs, set_point);
    } catch (const std::exception& error) {  // a construct the numeric form does not evaluate
        e.diagnostic = std::string("the equilibrium equations cannot be evaluated numerically: ") + error.what();
        return e;
    }
    const std::vector<Start> all = starts(model);
    const auto point_of = [&](const Eigen::VectorXd& z, const std::string& how) {
        Equilibrium p;
        p.found = true;
        p.how = how;
        for (size_t i = 0; i < n; ++i) p.x.push_back(z(static_cast<Eigen::Index>(i)));
        for (size_t j = 0; j < model.inputs.size(); ++j) p.u.push_back(z(static_cast<Eigen::Index>(n + j)));
        return p;
    };
    const double smallest = smallest_magnitude(model);
    size_t k = 0;
    if (model.operating_point.given()) {
        // The spec says where the plant runs: its equilibrium is the one.
        if (const auto solution = solve_from(*eq, all[0].z, smallest)) {
            Equilibrium hinted = point_of(rounded(snapped(*eq, *solution)), all[0].how);
            hinted.distinct = 1;
            return hinted;
        }
        k = 1;
    }
    // Otherwise every start: the equilibria the search meets, the origin's
    // first, the others by their distance from the hint (or the origin).
    std::vector<std::pair<Eigen::VectorXd, std::string>> found;
    const auto distance = [&](const Eigen::VectorXd& p) { return (p - all.front().z).head(static_cast<Eigen::Index>(n)).norm(); };
    for (; k < all.size(); ++k) {
        const auto solution = solve_from(*eq, all[k].z, smallest);
        if (!solution) continue;
        const Eigen::VectorXd z = rounded(snapped(*eq, *solution));
        bool seen = false;
        for (const auto& f : found) seen = seen || same_point(f.first, z, smallest);
        if (!seen) found.push_back({z, all[k].how});
        if (!every_start) break;  // the first equilibrium met: no other would change the verdict
    }
    if (found.empty()) {
        e.diagnostic = fmt::format("no equilibrium with the outputs at their set point was found inside the model's domain "
                                   "(a Gauss-Newton search from {} starts{}): give the states and inputs of one in [operating_point]",
                                   all.size(), model.operating_point.given() ? ", the spec's [operating_point] first" : "");
        return e;
    }
    // Nearer by more than rounding: of two equally near, the earlier start's, in every run.
    std::stable_sort(found.begin(), found.end(), [&](const auto& a, const auto& b) {
        const bool a_origin = a.second == "the origin", b_origin = b.second == "the origin";
        if (a_origin != b_origin) return a_origin;
        return distance(a.first) < distance(b.first) * (1 - 1e-9);
    });
    e = point_of(found.front().first, found.front().second);
    e.distinct = found.size();
    for (size_t i = 1; i < found.size() && i < kMaxOthers + 1; ++i) e.others.push_back(point_of(found[i].first, found[i].second));
    return e;
}

double round_to_digits(double value, int digits) {
    // strtod, not stod: a value that rounds past the largest double is inf,
    // and a subnormal stays one, where stod throws.
    return value == 0 || !std::isfinite(value) ? value : std::strtod(fmt::format("{:.{}g}", value, digits).c_str(), nullptr);
}

std::string stable_text(double value) {
    // Rounded to 10 digits first, so that two values one rounding apart print alike.
    return fmt::format("{:.6g}", round_to_digits(value, 10));
}

std::string equilibrium_text(const Model& model, const Equilibrium& e) {
    std::string s;
    for (size_t i = 0; i < e.x.size(); ++i) s += fmt::format("{}{} = {}", i ? ", " : "", model.states[i].name, stable_text(e.x[i]));
    for (size_t j = 0; j < e.u.size(); ++j) s += fmt::format("{}{} = {}", j ? ", " : "; ", model.inputs[j].name, stable_text(e.u[j]));
    return s;
}

}  // namespace ctrlgen
