// The lowered program read back as expressions: what each path through a
// function computes, as GiNaC expressions of the places it reads. The round
// trip Law -> program -> expressions is how tests show that the lowering
// (and every decision in it: temporaries, reciprocals, coefficients, the
// order of operations) computes the Law, without compiling any code.
#pragma once

#include "lower/program.hpp"

#include <ginac/ginac.h>

#include <map>
#include <string>
#include <vector>

namespace ctrlgen::lower {

// "p.m", "x[0]", "out.u[1]", "memory.hold_Ad(0, 1)": a place's key.
std::string place_key(const Place& place);

// e as an expression; each read is `values[key]`, or a symbol named by the
// key where `values` has none. Calls of the spec language's functions and
// the runtime's kernels become their GiNaC functions.
GiNaC::ex lift(const ExprPool& pool, ExprId e, const std::map<std::string, GiNaC::ex>& values);

// One way through a function body: the values of the places and locals it
// assigned, the last Mode it assigned to out.mode ("fault" after fault()).
struct LiftedPath {
    std::map<std::string, GiNaC::ex> values;
    std::string mode;
    // The boolean locals an `if` on the local itself (or on its negation)
    // has decided on this path, or that were set to true or false on it,
    // until the local is assigned again.
    std::map<std::string, bool> decided;
};

// Every path through `block` that returns, both ways at each `if` (its
// condition is not decided: a path is what one choice of branches computes),
// but one way at an `if` on a boolean local an earlier `if` on this path decided
// (a value computed ahead where a local holds, and again where it does not).
// Throws std::length_error beyond `limit` paths.
std::vector<LiftedPath> lift_paths(const ExprPool& pool, const Block& block, std::map<std::string, GiNaC::ex> values,
                                   size_t limit = 4096);

}  // namespace ctrlgen::lower
