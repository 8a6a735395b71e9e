// The size of an expression as GiNaC's own algorithms see it: the nodes of
// its tree, a shared subexpression counted at every place it occurs (subs,
// expand, normal and map walk a tree, not a graph, so this is their cost),
// and a definition counted as one node (they stop at its name) or as its
// expression written out (what without_definitions() would build).
#pragma once

#include <ginac/ginac.h>

#include <cstddef>

namespace ctrlgen {

// The tree's node count, or `limit + 1` as soon as it exceeds `limit`; linear
// in the expression's graph (each shared node is counted once and its count
// reused).
enum class Definitions { as_names, written_out };
size_t tree_size(const GiNaC::ex& e, size_t limit, Definitions definitions = Definitions::as_names);

// A bound on the terms of e.expand() before like terms combine (a product multiplies its factors' counts,
// a sum of k terms to a positive integer power n has C(k + n - 1, n)), or `limit + 1` as soon as it exceeds
// `limit`: what an expansion costs (GiNaC combines terms pairwise as it builds the sum), known before
// paying it. Linear in the expression's graph, as tree_size.
size_t expanded_terms(const GiNaC::ex& e, size_t limit);

}  // namespace ctrlgen
