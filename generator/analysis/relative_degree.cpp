#include "analysis/relative_degree.hpp"

#include "analysis/lie.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/numeric_form.hpp"
#include "symbolic/zero_test.hpp"


namespace ctrlgen {

using namespace GiNaC;

OutputDegree relative_degree(const ex& h, const matrix& f, const matrix& g, const lst& x) {
    OutputDegree out;
    out.h = h;
    const int n = static_cast<int>(x.nops());
    ex current = simplify_nonsmooth(h);
    for (int k = 0; k < n; ++k) {
        out.lie_f.push_back(current);
        std::vector<ex> row;
        bool nonzero = false;
        for (unsigned j = 0; j < g.cols(); ++j) {
            row.push_back(lie_derivative(current, column(g, j), x));
            nonzero = nonzero || !vanishes(row.back());
        }
        if (nonzero) {
            out.relative_degree = k + 1;
            out.lg_lf = row;
            out.lie_f.push_back(lie_derivative(current, f, x));
            return out;
        }
        current = lie_derivative(current, f, x);
    }
    out.diagnostic = "no relative degree: L_g L_f^k h vanishes identically for k = 0.." + std::to_string(n - 1) +
                     ", so no input ever reaches this output";
    return out;
}

PointDegree relative_degree_at(const OutputDegree& generic, const lst& point) {
    PointDegree out;
    if (!generic.relative_degree) {
        out.diagnostic = generic.diagnostic;
        return out;
    }
    // Decided in double only where its error bound tells the value from 0,
    // else exactly at the point (sign_at()), never by a value rounded in
    // GiNaC's term order: on the singular set L_g h is exactly 0, and its
    // double value was 0 or 1e-19 from run to run.
    bool nonzero = false;
    for (size_t j = 0; j < generic.lg_lf.size(); ++j) {
        PointSign sign = PointSign::undefined;
        try {
            const NumericForm::Bounded b = bounded_value_at(generic.lg_lf[j], point);
            sign = sign_is_certain(b) ? (b.value == 0 ? PointSign::zero : PointSign::positive) : sign_at(generic.lg_lf[j], point);
        } catch (const std::exception& error) {  // a symbol the point leaves free
            out.diagnostic = std::string("cannot be evaluated at this point: ") + error.what();
            return out;
        }
        if (sign == PointSign::undefined) {  // x1^x2 at x1 = 0, log(0), a division by zero
            out.diagnostic = "cannot be evaluated at this point: L_g" + std::to_string(j + 1) + " L_f^" +
                             std::to_string(*generic.relative_degree - 1) + " h has no real value here";
            return out;
        }
        nonzero = nonzero || sign != PointSign::zero;
    }
    if (nonzero) {
        out.relative_degree = generic.relative_degree;
        return out;
    }
    out.diagnostic = "undefined at this point: L_g L_f^" + std::to_string(*generic.relative_degree - 1) +
                     " h vanishes here although it is not identically zero (the point is on the singular set; "
                     "no input reaches the output's derivative " +
                     std::to_string(*generic.relative_degree) + " here)";
    return out;
}

}  // namespace ctrlgen
