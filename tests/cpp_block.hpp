// For the printer's tests (test_emit, test_hostile_inputs): a LoweringBlock
// (lower/block_lowering.hpp) whose statements and expressions are printed
// as C++ as they are lowered, so that a test reads the C++ a single
// expression becomes. The generator itself lowers whole modules and prints
// them once (print/cpp_header.hpp).
#pragma once

#include "lower/block_lowering.hpp"
#include "print/cpp_printer.hpp"

#include <string>
#include <vector>

namespace ctrlgen {

class CppBlock {
public:
    CppBlock(const ExpressionGraph& graph, std::string indent, const CppBlock* parent = nullptr, int* counter = nullptr)
        : block_(graph, pool_, parent ? &parent->block_ : nullptr, counter), indent_(std::move(indent)) {}
    CppBlock(const CppBlock&) = delete;
    CppBlock& operator=(const CppBlock&) = delete;

    void plan(const std::vector<int>& roots) { block_.plan(roots); }
    std::string expression(int root) { return cpp_expression(pool_, block_.expression(root)); }
    std::string unnamed_expression(int root) { return cpp_expression(pool_, block_.unnamed_expression(root)); }
    std::string take_lines() { return cpp_statements(pool_, block_.take_statements(), indent_); }
    int operations() const { return block_.operations(); }
    void use_coefficients(CoefficientSet* set) { block_.use_coefficients(set); }
    void print_later(std::set<std::string> symbols) { block_.print_later(std::move(symbols)); }
    void printed(const std::string& symbol) { block_.printed(symbol); }
    void pair_within(const std::vector<int>& roots) { block_.pair_within(roots); }

private:
    lower::ExprPool pool_;  // before block_, which keeps a reference to it
    LoweringBlock block_;
    std::string indent_;
};

}  // namespace ctrlgen
