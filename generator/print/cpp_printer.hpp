// The C++ spelling of the lowered program (lower/program.hpp): one function
// per expression and statement kind. It owns literals (Scalar(2)), the
// names of the math functions and runtime kernels (std::sqrt,
// ctrlgen::sign), the layout of statements (emit/layout.hpp) and nothing
// else: every decision of what is computed, and in which order, is the
// program's.
#pragma once

#include "lower/program.hpp"

#include <string>

namespace ctrlgen {

// Literal of the scalar type for a number: Scalar(2), Scalar(0.5).
std::string scalar_literal(const GiNaC::numeric& n);

// Scalar, bool, StateVector<Scalar>, ctrlgen::Matrix<Scalar, 2, 2>, Gains<Scalar>, Memory.
std::string cpp_type(const lower::Type& type);
std::string cpp_place(const lower::Place& place);
std::string cpp_expression(const lower::ExprPool& pool, lower::ExprId id);
// The statements of `block`, each line starting with `indent`.
std::string cpp_statements(const lower::ExprPool& pool, const lower::Block& block, const std::string& indent);

}  // namespace ctrlgen
