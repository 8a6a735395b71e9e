#include "cli/linearization.hpp"

#include "analysis/controllability.hpp"
#include "analysis/linearization.hpp"
#include "cli/text.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

namespace ctrlgen::cli {

using nlohmann::json;

namespace {

json rows(const Eigen::MatrixXd& M) {
    json out = json::array();
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
        json row = json::array();
        for (Eigen::Index j = 0; j < M.cols(); ++j) row.push_back(number(M(i, j)));
        out.push_back(row);
    }
    return out;
}

// Sorted so that the order is the matrix's, not the solver's: largest real
// part first, then largest imaginary part.
json eigenvalues(const Eigen::MatrixXd& A) {
    const Eigen::VectorXcd values = A.eigenvalues();
    std::vector<std::complex<double>> sorted(values.data(), values.data() + values.size());
    std::sort(sorted.begin(), sorted.end(), [](auto a, auto b) {
        return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag();
    });
    json out = json::array();
    for (const std::complex<double>& v : sorted) out.push_back(json::array({v.real(), v.imag()}));
    return out;
}

// "-1.5", "-1.5+2i", "-1.5-2i".
std::string complex_text(const json& pair) {
    const double im = pair.at(1).get<double>();
    if (im == 0) return values_text(pair.at(0));
    return values_text(pair.at(0)) + (im > 0 ? "+" : "-") + values_text(json(std::abs(im))) + "i";
}

}  // namespace

json linearization_view(const Model& m, const Point& point) {
    const unsigned n = static_cast<unsigned>(m.states.size()), k = static_cast<unsigned>(m.inputs.size()),
                   o = static_cast<unsigned>(m.outputs.size());
    std::vector<GiNaC::ex> h;
    for (const Output& y : m.outputs) h.push_back(y.expr);
    const LinearizationExpressions jacobians = linearization_expressions(m, h);
    const GiNaC::matrix &dA = jacobians.A, &dC = jacobians.C;
    Eigen::MatrixXd A(n, n), B(n, k), C(o, n);
    bool finite = true;
    auto entry = [&](const GiNaC::ex& e) {
        const double v = point.value(e);
        finite = finite && std::isfinite(v);
        return v;
    };
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < n; ++j) A(i, j) = entry(dA(i, j));
    for (unsigned i = 0; i < n; ++i)
        for (unsigned j = 0; j < k; ++j) B(i, j) = entry(jacobians.B(i, j));
    for (unsigned i = 0; i < o; ++i)
        for (unsigned j = 0; j < n; ++j) C(i, j) = entry(dC(i, j));
    json l;
    l["at"] = json::object();
    for (const auto& [name, value] : point.variables) l["at"][name] = number(value);
    l["A"] = rows(A);
    l["B"] = rows(B);
    l["C"] = rows(C);
    l["eigenvalues"] = json::array();
    l["controllability_rank"] = nullptr;
    l["observability_rank"] = nullptr;
    if (!finite || n == 0) return l;
    l["eigenvalues"] = eigenvalues(A);
    l["controllability_rank"] = controllability_rank(A, B);
    l["observability_rank"] = controllability_rank(A.transpose(), C.transpose());
    return l;
}

std::string linearization_text(const json& l) {
    std::string at;
    for (const auto& [name, value] : l.at("at").items()) at += (at.empty() ? "" : ", ") + name + "=" + values_text(value);
    std::string s = "linearization" + (at.empty() ? std::string() : " at " + at) + ":\n";
    s += "  A = " + values_text(l.at("A")) + "\n  B = " + values_text(l.at("B")) + "\n  C = " + values_text(l.at("C")) + "\n";
    const size_t n = l.at("A").size();
    if (l.at("controllability_rank").is_null()) {
        if (n) s += "  eigenvalues and ranks: none (an entry has no value at this point)\n";
        return s;
    }
    std::string values;
    for (const json& v : l.at("eigenvalues")) values += (values.empty() ? "" : ", ") + complex_text(v);
    s += "  eigenvalues of A: " + values + "\n";
    s += fmt::format("  controllability rank {} of {}, observability rank {} of {}\n", values_text(l.at("controllability_rank")), n,
                     values_text(l.at("observability_rank")), n);
    return s;
}

}  // namespace ctrlgen::cli
