#include "symbolic/function_algebra.hpp"

#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/expression_size.hpp"
#include "symbolic/zero_test.hpp"

#include <algorithm>
#include <optional>
#include <string>

namespace ctrlgen {

using namespace GiNaC;

ex reduce_trig(const ex& e) {
    if (!e.has(cos(wild(0)))) return e;
    return e.subs(pow(cos(wild(0)), 2) == 1 - pow(sin(wild(0)), 2), subs_options::algebraic).expand();
}

namespace {

// ---------------------------------------------------------------------------
// Entries of the elimination kept small and deterministic.

size_t size_bound = 0;  // 0: none


}  // namespace

SizeBound::SizeBound(size_t limit) : saved_(size_bound) { size_bound = limit; }
SizeBound::~SizeBound() { size_bound = saved_; }

SizeBoundExceeded::SizeBoundExceeded(size_t nodes)
    : std::runtime_error("an expression of more than " + std::to_string(nodes) + " nodes"), limit(nodes) {}

ex tidy(const ex& e) {
    if (size_bound && tree_size(e, size_bound) > size_bound) throw SizeBoundExceeded(size_bound);
    ex nd = simplify_nonsmooth(e).normal().numer_denom();
    ex num = simplify(nd.op(0)), den = simplify(nd.op(1));
    const ex num_reduced = reduce_trig(num), den_reduced = reduce_trig(den);
    if (!num_reduced.is_equal(num) || !den_reduced.is_equal(den)) {  // an identity may now cancel
        nd = (num_reduced / den_reduced).normal().numer_denom();
        num = simplify(nd.op(0));
        den = simplify(nd.op(1));
    }
    if (num.is_zero()) return 0;
    const ex minus = (-den).expand();
    const std::string a = to_text(den), b = to_text(minus);
    if (b.size() < a.size() || (b.size() == a.size() && b < a)) {
        num = (-num).expand();
        den = minus;
    }
    return simplify_nonsmooth(num / den);
}

namespace {

size_t complexity(const ex& e) { return to_text(e).size(); }

// ---------------------------------------------------------------------------
// Linear algebra over the functions of x.

void eliminate(std::vector<Row>& rows, size_t pivot_row, size_t column) {
    Row& p = rows[pivot_row];
    const ex pivot = p[column];
    for (ex& entry : p) entry = tidy(entry / pivot);
    p[column] = 1;
    for (size_t i = 0; i < rows.size(); ++i) {
        if (i == pivot_row || rows[i][column].is_zero()) continue;
        const ex factor = rows[i][column];
        for (size_t j = 0; j < p.size(); ++j)
            if (!p[j].is_zero()) rows[i][j] = tidy(rows[i][j] - factor * p[j]);
        rows[i][column] = 0;
    }
}

}  // namespace

Echelon echelon(std::vector<Row> rows, size_t columns) {
    Echelon out;
    size_t r = 0;
    for (size_t c = 0; c < columns && r < rows.size(); ++c) {
        std::optional<size_t> best;
        for (size_t i = r; i < rows.size(); ++i) {
            if (vanishes(rows[i][c])) {
                rows[i][c] = 0;
                continue;
            }
            if (!best || complexity(rows[i][c]) < complexity(rows[*best][c])) best = i;
        }
        if (!best) continue;
        std::swap(rows[r], rows[*best]);
        eliminate(rows, r, c);
        out.pivots.push_back(c);
        ++r;
    }
    rows.resize(r);  // the rest are zero: every column was found zero in them
    out.rows = std::move(rows);
    return out;
}

std::vector<Row> kernel(const std::vector<Row>& M, size_t columns) {
    const Echelon E = echelon(M, columns);
    std::vector<Row> out;
    for (size_t q = 0; q < columns; ++q) {
        if (std::find(E.pivots.begin(), E.pivots.end(), q) != E.pivots.end()) continue;
        Row c(columns, 0);
        c[q] = 1;
        for (size_t r = 0; r < E.rows.size(); ++r) c[E.pivots[r]] = tidy(-E.rows[r][q]);
        out.push_back(c);
    }
    return out;
}

ex dot(const Row& w, const Row& v) {
    ex sum = 0;
    for (size_t i = 0; i < w.size(); ++i)
        if (!w[i].is_zero() && !v[i].is_zero()) sum += w[i] * v[i];
    return tidy(sum);
}

}  // namespace ctrlgen
