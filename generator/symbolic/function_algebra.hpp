// Linear algebra over the field of functions of x: rows of GiNaC expressions
// reduced by Gauss-Jordan elimination, with the zero test of zero_test.hpp
// deciding which entries vanish and every entry kept as a tidy, canonical
// quotient. What the flatness analysis builds its codistributions with.
#pragma once

#include <ginac/ginac.h>

#include <stdexcept>
#include <vector>

namespace ctrlgen {

using Row = std::vector<GiNaC::ex>;

// While one is alive, tidy() refuses (throws SizeBoundExceeded) an
// expression of more than `nodes` nodes: normal() of a large quotient of
// transcendental atoms can run for minutes, and the caller would rather stop
// with a diagnostic. Node counts do not depend on GiNaC's term order, so the
// same model stops at the same step in every run.
class SizeBound {
public:
    explicit SizeBound(size_t nodes);
    ~SizeBound();
    SizeBound(const SizeBound&) = delete;
    SizeBound& operator=(const SizeBound&) = delete;

private:
    size_t saved_;
};

struct SizeBoundExceeded : std::runtime_error {
    explicit SizeBoundExceeded(size_t limit);
    size_t limit;
};

// cos(a)^2 -> 1 - sin(a)^2 in a polynomial, expanded: a normal form modulo
// sin^2 + cos^2 = 1, so that identities cancel instead of piling up (e
// itself when it has no cos).
GiNaC::ex reduce_trig(const GiNaC::ex& e);

// e as numerator / denominator, both expanded, common factors cancelled,
// identities of sin and cos reduced, and the sign of the denominator chosen
// by canonical text (normal() picks it by hash order).
GiNaC::ex tidy(const GiNaC::ex& e);

struct Echelon {
    std::vector<Row> rows;        // reduced: rows[r][pivots[r]] = 1, 0 in the other pivot columns
    std::vector<size_t> pivots;
};

// Gauss-Jordan elimination; the pivot of each column is its simplest
// non-zero entry, which keeps the entries short. Ranks are generic: valid
// where no pivot vanishes.
Echelon echelon(std::vector<Row> rows, size_t columns);

// A basis of {c : M c = 0}, M given by its rows: one vector per free column.
std::vector<Row> kernel(const std::vector<Row>& M, size_t columns);

// sum_i w_i v_i, tidied.
GiNaC::ex dot(const Row& w, const Row& v);

}  // namespace ctrlgen
