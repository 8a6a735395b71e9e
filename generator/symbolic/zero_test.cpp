#include "symbolic/zero_test.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/stable_hash.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Points per test: a non-zero analytic function vanishes only on a set of
// measure zero, so one point decides it; four guard against rounding. With
// abs, sign or side an expression can vanish on a whole region (|x| - x for
// x > 0): twelve points with independent signs miss the other side with
// probability 2^-12.
constexpr int smooth_points = 4;
constexpr int nonsmooth_points = 12;
// Attempts per point before giving up on it (the point is outside the
// expression's real domain, or on a pole); after half of them every value is
// taken positive, the domain of sqrt and log of physical parameters.
constexpr int attempts = 16;
// Points confirmed in high precision when double cannot tell.
constexpr int precise_points = 3;
constexpr int low_digits = 40, high_digits = 80;
// Decisions at a point: the numbers are exact, so only the constants' own
// rounding is noise; twice the digits of vanishes() tells a value of 10^-60
// of its terms' size from it.
constexpr int point_low_digits = 80, point_high_digits = 160;

// The sample points. A symbol's value depends on its name (and, among
// symbols of one name, their creation order), the point and the attempt:
// never on GiNaC's hash order, so verdicts are the same in every run. Values
// are k / 2^21 with |value| in [0.5, 2): exact in double and in CLN.
class Sampler {
public:
    explicit Sampler(const std::vector<ex>& symbols) {
        // symbols come sorted by name, then serial: equal names are neighbours.
        size_t duplicate = 0;
        for (size_t i = 0; i < symbols.size(); ++i) {
            const std::string name = ex_to<symbol>(symbols[i]).get_name();
            duplicate = i > 0 && ex_to<symbol>(symbols[i - 1]).get_name() == name ? duplicate + 1 : 0;
            keys_.push_back(name + "#" + std::to_string(duplicate));
        }
    }
    std::vector<numeric> point(int index, int attempt) const {
        std::vector<numeric> out;
        for (const std::string& key : keys_) {
            const std::uint64_t h = stable_hash(key + "@" + std::to_string(index) + "/" + std::to_string(attempt));
            const long k = (1L << 20) + 3 * static_cast<long>(h & ((1u << 20) - 1));
            const bool negative = attempt < attempts / 2 && ((h >> 40) & 1);
            out.push_back(numeric(negative ? -k : k, 1L << 21));
        }
        return out;
    }

private:
    std::vector<std::string> keys_;
};

std::vector<double> to_doubles(const std::vector<numeric>& point) {
    std::vector<double> out;
    for (const numeric& v : point) out.push_back(double_of(v));
    return out;
}

bool nonsmooth(const ex& e) { return e.has(abs(wild())) || e.has(sign(wild())) || e.has(side(wild())) ||
                                     e.has(project(wild(0), wild(1), wild(2), wild(3))); }

bool symbolic_zero(const ex& e) {
    const ex s = simplify(e);
    return s.is_zero() || simplify_nonsmooth(s.normal()).is_zero();
}

// Not zero at this point: the two precisions agree on a non-zero value.
// Rounding noise of a zero is about 10^-digits of the terms' size and
// differs between the two; a true value is the same in both. False where
// the point is outside the domain in high precision.
bool precise_nonzero(const NumericForm& form, const std::vector<numeric>& point) {
    const auto low = form.evaluate_precise(point, low_digits);
    const auto high = form.evaluate_precise(point, high_digits);
    if (!low || !high) return false;
    const numeric& a = (*low)[0];
    const numeric& b = (*high)[0];
    if (b.is_zero()) return false;
    return abs(a - b) <= abs(b) * numeric(1, 10000000000L);
}

}  // namespace

bool vanishes(const ex& e) {
    if (e.is_zero()) return true;
    if (is_exactly_a<numeric>(e)) return false;
    std::optional<NumericForm> form;
    try {
        form.emplace(std::vector<ex>{e});
    } catch (const std::invalid_argument&) {  // a function the numeric form does not know
        return symbolic_zero(e);
    }
    const Sampler sampler(form->variables());
    const int points = nonsmooth(e) ? nonsmooth_points : smooth_points;
    std::vector<std::vector<numeric>> undecided;
    bool any_point = false;
    for (int p = 0; p < points; ++p) {
        for (int attempt = 0; attempt < attempts; ++attempt) {
            const std::vector<numeric> point = sampler.point(p, attempt);
            const NumericForm::Bounded v = form->evaluate_bounded(to_doubles(point))[0];
            if (!std::isfinite(v.value)) continue;  // outside the domain or on a pole: another point
            any_point = true;
            if (std::fabs(v.value) > 1e4 * v.error) return false;  // far above any rounding: not zero
            if (undecided.size() < precise_points) undecided.push_back(point);
            break;
        }
    }
    if (!any_point) return symbolic_zero(e);
    for (const std::vector<numeric>& point : undecided)
        if (precise_nonzero(*form, point)) return false;
    return true;
}

bool vanishes_within(const std::vector<ex>& terms, double relative) {
    ex sum = 0;
    for (const ex& t : terms) sum += t;
    if (relative == 0) return vanishes(sum);
    std::optional<NumericForm> form;
    try {
        form.emplace(terms);
    } catch (const std::invalid_argument&) {  // a function the numeric form does not know
        return symbolic_zero(sum);
    }
    const Sampler sampler(form->variables());
    const int points = std::any_of(terms.begin(), terms.end(), nonsmooth) ? nonsmooth_points : smooth_points;
    for (int p = 0; p < points; ++p)
        for (int attempt = 0; attempt < attempts; ++attempt) {
            const std::vector<NumericForm::Bounded> v = form->evaluate_bounded(to_doubles(sampler.point(p, attempt)));
            double total = 0, scale = 0, error = 0;
            for (const NumericForm::Bounded& t : v) total += t.value, scale += std::fabs(t.value), error += t.error;
            if (!std::isfinite(total) || !std::isfinite(scale) || !std::isfinite(error)) continue;  // another point
            // The terms' size: their magnitudes, or the operations' inside
            // them where those cancel (the rounding bound scaled back).
            const double size = std::max(scale, error / 0x1p-53);
            if (std::fabs(total) > relative * size + 1e4 * error) return false;
            break;
        }
    // No point where the terms are finite (a folded parameter of 1e-154 squares to 0): no
    // evaluation decides, and the terms hold roundings, so no symbolic test can (GiNaC's normal()
    // of them ran for minutes: fuzz_minute, case 934). Nothing shows a mismatch.
    return true;
}

lst exact_point(const lst& point) {
    lst out;
    for (const ex& relation : point) {
        const ex value = relation.rhs();
        const bool inexact = is_a<numeric>(value) && ex_to<numeric>(value).is_real() && !ex_to<numeric>(value).is_rational();
        out.append(inexact ? relation.lhs() == exact_rational(double_of(ex_to<numeric>(value))) : relation);
    }
    return out;
}

namespace {

// e at the exact point: an exact number, or a numeric expression (sqrt(2),
// sin(1/3)) in `rest`, or undefined (a division by zero, log(0)).
struct ExactValue {
    bool undefined = false;
    std::optional<numeric> number;
    ex rest;
};

ExactValue exact_value(const ex& e, const lst& point) {
    ExactValue out;
    ex v;
    try {
        v = e.subs(exact_point(point), subs_options::no_pattern);
    } catch (const std::exception&) {  // GiNaC's own evaluation: 1/0, log(0), 0^-1
        out.undefined = true;
        return out;
    }
    if (!symbols_of(v).empty())
        throw std::runtime_error("expression is not numeric after substitution: " +
                                 ex_to<symbol>(symbols_of(v).front()).get_name() + " has no value");
    if (is_exactly_a<numeric>(v)) {
        if (!ex_to<numeric>(v).is_real()) out.undefined = true;
        else out.number = ex_to<numeric>(v);
        return out;
    }
    out.rest = v;
    return out;
}

// The 80- and 160-digit values of a numeric expression; empty where either is
// undefined (a pole, not real) or the expression has a function the numeric
// form does not know.
std::optional<std::pair<numeric, numeric>> precise_values(const ex& e) {
    std::optional<NumericForm> form;
    try {
        form.emplace(std::vector<ex>{e}, std::vector<ex>{});
    } catch (const std::invalid_argument&) {  // a function the numeric form does not know: GiNaC's evalf
        const long saved = static_cast<long>(Digits);
        std::optional<std::pair<numeric, numeric>> out;
        try {
            Digits = point_low_digits;
            const ex low = e.evalf();
            Digits = point_high_digits;
            const ex high = e.evalf();
            if (is_a<numeric>(low) && is_a<numeric>(high) && ex_to<numeric>(low).is_real() && ex_to<numeric>(high).is_real())
                out = std::pair{ex_to<numeric>(low), ex_to<numeric>(high)};
        } catch (const std::exception&) {
        }
        Digits = saved;
        return out;
    }
    const auto low = form->evaluate_precise({}, point_low_digits);
    const auto high = form->evaluate_precise({}, point_high_digits);
    if (!low || !high) return std::nullopt;
    return std::pair{(*low)[0], (*high)[0]};
}

PointSign sign_of(const numeric& n) {
    return n.is_zero() ? PointSign::zero : n.is_positive() ? PointSign::positive : PointSign::negative;
}

// The decision on the 80- and 160-digit values of a numeric expression
// (empty: undefined); see sign_at() in the header.
PointSign sign_of_values(const std::optional<std::pair<numeric, numeric>>& values) {
    if (!values) return PointSign::undefined;
    const numeric a = abs(values->first), b = abs(values->second);
    if (!b.is_zero() && abs(values->first - values->second) <= b * numeric(1, 10000000000L)) return sign_of(values->second);
    if (b.is_zero() || b <= a * numeric(1, 10).power(40) || (a.is_zero() && b <= numeric(1, 10).power(120)))
        return PointSign::zero;
    return PointSign::undefined;
}

}  // namespace

PointSign sign_at(const ex& e, const lst& point) {
    const ExactValue v = exact_value(e, point);
    if (v.undefined) return PointSign::undefined;
    if (v.number) return sign_of(*v.number);
    return sign_of_values(precise_values(v.rest));
}

double exact_value_at(const ex& e, const lst& point) {
    const ExactValue v = exact_value(e, point);
    const char* const undefined = "no real value at this point (a division by zero or outside the domain)";
    if (v.undefined) throw UndefinedValue(undefined);
    if (v.number) return double_of(*v.number);
    const auto values = precise_values(v.rest);
    switch (sign_of_values(values)) {
    case PointSign::undefined: throw UndefinedValue(undefined);
    case PointSign::zero: return 0;
    default: return double_of(values->first);
    }
}

size_t generic_rank(const std::vector<std::vector<ex>>& rows, size_t columns) {
    if (rows.empty() || columns == 0) return 0;
    std::vector<ex> entries;
    for (const std::vector<ex>& row : rows) entries.insert(entries.end(), row.begin(), row.end());
    const auto symbolic_rank = [&] {
        matrix M(static_cast<unsigned>(rows.size()), static_cast<unsigned>(columns));
        for (unsigned i = 0; i < rows.size(); ++i)
            for (unsigned j = 0; j < columns; ++j) M(i, j) = rows[i][j];
        return static_cast<size_t>(M.rank());
    };
    std::optional<NumericForm> form;
    try {
        form.emplace(entries);
    } catch (const std::invalid_argument&) {
        return symbolic_rank();
    }
    const Sampler sampler(form->variables());
    size_t best = 0;
    bool any_point = false;
    constexpr int digits = 60;
    const numeric threshold = numeric(1, 10).power(30);  // relative to the largest entry
    for (int p = 0; p < 2; ++p) {
        for (int attempt = 0; attempt < attempts; ++attempt) {
            const std::optional<std::vector<numeric>> values = form->evaluate_precise(sampler.point(p, attempt), digits);
            if (!values) continue;
            any_point = true;
            std::vector<std::vector<numeric>> M(rows.size(), std::vector<numeric>(columns));
            numeric largest = 0;
            for (size_t i = 0; i < rows.size(); ++i)
                for (size_t j = 0; j < columns; ++j) {
                    M[i][j] = (*values)[i * columns + j];
                    if (abs(M[i][j]) > largest) largest = abs(M[i][j]);
                }
            const numeric tiny = largest * threshold;
            size_t rank = 0;
            for (size_t c = 0; c < columns && rank < M.size(); ++c) {
                size_t pivot = rank;
                for (size_t i = rank + 1; i < M.size(); ++i)
                    if (abs(M[i][c]) > abs(M[pivot][c])) pivot = i;
                if (abs(M[pivot][c]) <= tiny) continue;
                std::swap(M[rank], M[pivot]);
                for (size_t i = rank + 1; i < M.size(); ++i) {
                    const numeric factor = M[i][c] / M[rank][c];
                    for (size_t j = c; j < columns; ++j) M[i][j] -= factor * M[rank][j];
                }
                ++rank;
            }
            best = std::max(best, rank);
            break;
        }
    }
    return any_point ? best : symbolic_rank();
}

size_t generic_rank(const matrix& M) {
    std::vector<std::vector<ex>> rows(M.rows(), std::vector<ex>(M.cols()));
    for (unsigned i = 0; i < M.rows(); ++i)
        for (unsigned j = 0; j < M.cols(); ++j) rows[i][j] = M(i, j);
    return generic_rank(rows, M.cols());
}

}  // namespace ctrlgen
