#include "synthesis/keys.hpp"

#include "spec/parse.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

namespace ctrlgen {


ControllerKeys::ControllerKeys(const Model& model, const ControllerRequest& request, std::vector<std::string> allowed,
                               std::string table)
    : model_(model), request_(request), table_(std::move(table)) {
    check_table(request.keys, "", allowed);
}

void ControllerKeys::check_table(const Value& table, const std::string& key, const std::vector<std::string>& allowed) const {
    if (table.kind != Value::Kind::table) fail(table, key, "must be a table");
    for (const auto& [k, v] : table.entries)
        if (std::find(allowed.begin(), allowed.end(), k) == allowed.end())
            throw SpecError(v.where, owner() + ": unknown key `" + (key.empty() ? "" : key + ".") + k +
                                         "` for method `" + request_.method + "` (expected " + one_of(allowed) + ")");
}

void ControllerKeys::fail(const Value& at, const std::string& key, const std::string& what) const {
    throw SpecError(at.where, owner() + ": key `" + key + "`: " + what);
}

void ControllerKeys::fail(const std::string& what) const { throw SpecError(request_.where, owner() + ": " + what); }

bool ControllerKeys::accepts_unstable_zero_dynamics() const {
    const Value* v = get("zero_dynamics");
    if (!v) return false;
    const std::string policy = string(*v, "zero_dynamics");
    if (policy != "accept_unstable" && policy != "refuse")
        fail(*v, "zero_dynamics", "must be \"accept_unstable\" (generate the law although its zero dynamics are unstable or "
                                  "undecided, with a warning) or \"refuse\" (the default)");
    return policy == "accept_unstable";
}

std::vector<size_t> ControllerKeys::outputs() const {
    std::vector<size_t> out;
    const Value* v = get("outputs");
    if (!v) {
        for (size_t i = 0; i < model_.outputs.size(); ++i) out.push_back(i);
        if (out.empty()) fail("the model declares no [[output]] to control");
        return out;
    }
    if (v->kind != Value::Kind::array) fail(*v, "outputs", "must be an array of output names");
    for (const Value& item : v->items) {
        const std::string name = string(item, "outputs");
        size_t k = 0;
        while (k < model_.outputs.size() && model_.outputs[k].name != name) ++k;
        if (k == model_.outputs.size()) fail(item, "outputs", "unknown output `" + name + "`");
        if (std::find(out.begin(), out.end(), k) != out.end()) fail(item, "outputs", "output `" + name + "` is named twice");
        out.push_back(k);
    }
    if (out.empty()) fail(*v, "outputs", "names no output");
    return out;
}

double ControllerKeys::number(const Value& v, const std::string& key) const {
    if (v.kind != Value::Kind::number) fail(v, key, "must be a number");
    return v.number;
}

std::string ControllerKeys::string(const Value& v, const std::string& key) const {
    if (v.kind != Value::Kind::string) fail(v, key, "must be a string");
    return v.string;
}

bool ControllerKeys::boolean(const Value& v, const std::string& key) const {
    if (v.kind != Value::Kind::boolean) fail(v, key, "must be true or false");
    return v.boolean;
}

bool ControllerKeys::flag(const std::string& key) const {
    const Value* v = get(key);
    return v && boolean(*v, key);
}

std::vector<std::vector<double>> ControllerKeys::number_rows(const Value& v, const std::string& key) const {
    if (v.kind != Value::Kind::array) fail(v, key, "must be an array of arrays of numbers, one array per output");
    std::vector<std::vector<double>> rows;
    for (const Value& row : v.items) {
        if (row.kind != Value::Kind::array) fail(row, key, "must be an array of arrays of numbers, one array per output");
        rows.emplace_back();
        for (const Value& x : row.items) rows.back().push_back(number(x, key));
    }
    return rows;
}

std::vector<std::vector<std::complex<double>>> ControllerKeys::pole_rows(const Value& v, const std::string& key) const {
    if (v.kind != Value::Kind::array) fail(v, key, "must be an array of arrays of poles, one array per output");
    std::vector<std::vector<std::complex<double>>> rows;
    for (const Value& row : v.items) {
        if (row.kind != Value::Kind::array) fail(row, key, "must be an array of arrays of poles, one array per output");
        rows.emplace_back();
        for (const Value& p : row.items) {
            if (p.kind == Value::Kind::number) {
                rows.back().emplace_back(p.number, 0.0);
            } else if (p.kind == Value::Kind::array && p.items.size() == 2) {
                const double re = number(p.items[0], key), im = number(p.items[1], key);
                rows.back().emplace_back(re, im);
                rows.back().emplace_back(re, -im);
            } else {
                fail(p, key, "a pole is a number or a pair [re, im] standing for re +- i im");
            }
        }
    }
    return rows;
}

std::vector<double> characteristic_coefficients(const std::vector<std::complex<double>>& poles) {
    std::vector<std::complex<double>> c{1.0};  // c[k]: coefficient of s^k
    for (const auto& p : poles) {
        std::vector<std::complex<double>> next(c.size() + 1, 0.0);
        for (size_t k = 0; k < c.size(); ++k) {
            next[k + 1] += c[k];
            next[k] -= p * c[k];
        }
        c = next;
    }
    std::vector<double> alpha;
    for (size_t k = 0; k + 1 < c.size(); ++k) alpha.push_back(c[k].real());
    return alpha;
}

std::vector<std::complex<double>> characteristic_roots(const std::vector<double>& alpha) {
    const Eigen::Index r = static_cast<Eigen::Index>(alpha.size());
    if (r == 0) return {};
    // |alpha^0| is the product of the root magnitudes.
    const double sigma = alpha[0] != 0 ? std::pow(std::fabs(alpha[0]), 1.0 / static_cast<double>(r)) : 1.0;
    Eigen::MatrixXd companion = Eigen::MatrixXd::Zero(r, r);
    for (Eigen::Index i = 0; i + 1 < r; ++i) companion(i, i + 1) = 1;
    for (Eigen::Index k = 0; k < r; ++k)
        companion(r - 1, k) = -alpha[static_cast<size_t>(k)] / std::pow(sigma, static_cast<double>(r - k));
    Eigen::EigenSolver<Eigen::MatrixXd> solver(companion, false);
    std::vector<std::complex<double>> roots;
    for (Eigen::Index i = 0; i < r; ++i) roots.push_back(sigma * solver.eigenvalues()(i));
    std::sort(roots.begin(), roots.end(), [](auto a, auto b) {
        return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag();
    });
    return roots;
}

namespace {

// A finite double as the rational it is: mantissa 2^exponent, exactly.
GiNaC::numeric exact_rational(double value) {
    int exponent = 0;
    const double fraction = std::frexp(value, &exponent);
    const GiNaC::numeric mantissa(static_cast<long>(std::ldexp(fraction, 53)));
    return mantissa * GiNaC::numeric(2).power(exponent - 53);
}

}  // namespace

RouthHurwitz routh_hurwitz(const std::vector<double>& alpha) {
    // Coefficients from the highest power: 1, alpha^(r-1), ..., alpha^0.
    std::vector<GiNaC::numeric> c{1};
    for (auto a = alpha.rbegin(); a != alpha.rend(); ++a) c.push_back(exact_rational(*a));
    std::vector<GiNaC::numeric> above, row;
    for (size_t k = 0; k < c.size(); k += 2) above.push_back(c[k]);
    for (size_t k = 1; k < c.size(); k += 2) row.push_back(c[k]);
    RouthHurwitz result;
    std::vector<GiNaC::numeric> first_column{above[0]};
    // One row per power of s below the highest: r rows after the first.
    for (size_t n = 0; n < alpha.size(); ++n) {
        row.resize(std::max(row.size(), size_t{1}), 0);
        if (row[0].is_zero()) {
            result.degenerate = true;
            return result;
        }
        first_column.push_back(row[0]);
        std::vector<GiNaC::numeric> next;
        for (size_t j = 0; j + 1 < above.size(); ++j) {
            const GiNaC::numeric right = j + 1 < row.size() ? row[j + 1] : GiNaC::numeric(0);
            next.push_back((row[0] * above[j + 1] - above[0] * right) / row[0]);
        }
        above = row;
        row = next;
    }
    for (size_t k = 1; k < first_column.size(); ++k)
        if (first_column[k].is_positive() != first_column[k - 1].is_positive()) ++result.sign_changes;
    result.hurwitz = result.sign_changes == 0;
    return result;
}

}  // namespace ctrlgen
