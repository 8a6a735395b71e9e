// The connected components of a graph on n indices, for every stage that
// splits a linear system into parts that do not couple (the Lyapunov solve
// of decentralised loops, the exact step of a law's linear states).
#pragma once

#include <algorithm>
#include <cstddef>
#include <map>
#include <vector>

namespace ctrlgen {

// The groups of 0..n-1 that couples(i, j) joins, directly or through others.
// Each group in increasing order, the groups in the order of their first index.
template <typename Couples>
std::vector<std::vector<size_t>> connected_groups(size_t n, const Couples& couples) {
    std::vector<size_t> root(n);
    for (size_t i = 0; i < n; ++i) root[i] = i;
    const auto find = [&](size_t i) {
        while (root[i] != i) i = root[i];
        return i;
    };
    for (size_t i = 0; i < n; ++i)
        for (size_t j = 0; j < n; ++j)
            if (couples(i, j)) {
                const size_t a = find(i), b = find(j);
                root[std::max(a, b)] = std::min(a, b);  // the smallest index roots each group
            }
    std::vector<std::vector<size_t>> groups;
    std::map<size_t, size_t> group_of_root;
    for (size_t i = 0; i < n; ++i) {
        const auto [it, added] = group_of_root.try_emplace(find(i), groups.size());
        if (added) groups.emplace_back();
        groups[it->second].push_back(i);
    }
    return groups;
}

}  // namespace ctrlgen
