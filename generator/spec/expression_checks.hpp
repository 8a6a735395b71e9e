// What the spec reader checks of an expression's text before GiNaC parses it,
// and of the expression after: characters outside the expression language,
// and nesting deep enough to overflow the stack of a recursive algorithm
// (GiNaC's parser, and GiNaC's and ctrlgen's walks over expression trees).
// Each failure is a SpecError at `where` that starts with `context` (the key
// and its owner).
#pragma once

#include "spec/model.hpp"

#include <ginac/ginac.h>

#include <string>

namespace ctrlgen {

// At most this many levels of nesting in an expression's text: each open
// parenthesis (a function call's too) and each sign in front of an operand
// opens one. GiNaC's recursive-descent parser overflows an 8 MiB stack near
// 8,000; no real model comes near 200.
inline constexpr int kMaxExpressionNesting = 200;

// At most this many operations deep, with the definitions an expression uses
// written out (a definition of a definition of ... counts each level): the
// generator's tree walks overflow the stack beyond about 5,000. A single
// expression within kMaxExpressionNesting stays far below it.
inline constexpr int kMaxExpressionDepth = 1000;

// Refuses a character that no name, number or operator of the expression
// language uses (anything not ASCII, a control character other than
// whitespace), naming it and its column: GiNaC would stop at it and report
// the name before it as unknown (`x` for `x₁`).
void check_expression_characters(const std::string& text, const Location& where, const std::string& context);

// At most this many function calls inside one another (sin(cos(...))): the
// chain rule makes each Lie derivative of such a nest a product of all its
// levels, and a law's derivatives of it cost about the fourth power of the
// depth (100 sines deep: 34 s to analyze amb_voltage1 with it as an output,
// 40: 0.8 s). Models nest two or three.
inline constexpr int kMaxFunctionNesting = 32;

// Refuses text with calls nested deeper than kMaxFunctionNesting.
void check_function_nesting(const std::string& text, const Location& where, const std::string& context);

// Refuses a call of a function the expression language does not have (the
// `in_spec` entries of symbolic/functions.hpp, which the message lists) or
// with another number of arguments than the function takes.
void check_function_calls(const std::string& text, const Location& where, const std::string& context);

// Refuses text nested deeper than kMaxExpressionNesting.
void check_expression_nesting(const std::string& text, const Location& where, const std::string& context);

// Refuses an expression more than kMaxExpressionDepth operations deep.
void check_expression_depth(const GiNaC::ex& e, const std::string& text, const Location& where,
                            const std::string& context);

// The text with every sign that follows an operator bound to its operand in
// parentheses: x*-y + z -> x*(-y) + z, x^-2*y -> x^(-2)*y, x - -y + z ->
// x - (-y) + z. GiNaC's parser reads such a sign as applying to all that
// follows it (x*-y + z as x*(z - y), x^-2*y as x^(-2*y)): a wrong law from
// a spec that reads right. The operand is what the sign binds by the usual
// precedence: a number, a name, a call or a parenthesis, with the powers
// that follow it (-y^2 is -(y^2)). Signs elsewhere (at the start, after `(`
// or `,`) GiNaC reads right and are left as they are.
std::string with_signs_bound(const std::string& text);

}  // namespace ctrlgen
