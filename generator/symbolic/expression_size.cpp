#include "symbolic/expression_size.hpp"

#include "symbolic/definition.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

namespace ctrlgen {

using namespace GiNaC;

namespace {

class TreeSize {
public:
    TreeSize(size_t limit, Definitions definitions) : limit_(limit), definitions_(definitions) {}

    size_t of(const ex& e) {
        if (e.nops() == 0) return 1;
        if (is_exactly_a<definition>(e)) {
            if (definitions_ == Definitions::as_names) return 1;
            const void* identity = ex_to<definition>(e).identity();
            if (const auto found = known_.find(identity); found != known_.end()) return found->second;
            const size_t size = of(ex_to<definition>(e).expression());
            known_.emplace(identity, size);
            return size;
        }
        const void* node = &ex_to<basic>(e);
        if (const auto found = known_.find(node); found != known_.end()) return found->second;
        size_t size = 1;
        for (size_t i = 0; i < e.nops() && size <= limit_; ++i) size += of(e.op(i));
        if (size > limit_) size = limit_ + 1;
        known_.emplace(node, size);
        alive_.push_back(e);  // so that no address is reused for another node
        return size;
    }

private:
    size_t limit_;
    Definitions definitions_;
    std::unordered_map<const void*, size_t> known_;  // definitions by identity, other nodes by address
    std::vector<ex> alive_;
};

class ExpandedTerms {
public:
    explicit ExpandedTerms(size_t limit) : limit_(limit) {}

    size_t of(const ex& e) {
        if (!(is_exactly_a<add>(e) || is_exactly_a<mul>(e) || is_exactly_a<power>(e)))
            return 1;  // a symbol, a number, a definition's name, a function: one term (its arguments expand inside it)
        const void* node = &ex_to<basic>(e);
        if (const auto found = known_.find(node); found != known_.end()) return found->second;
        const size_t terms = counted(e);
        known_.emplace(node, terms);
        alive_.push_back(e);  // so that no address is reused for another node
        return terms;
    }

private:
    size_t counted(const ex& e) {
        if (is_exactly_a<power>(e)) {
            const ex& exponent = e.op(1);
            if (!exponent.info(info_flags::posint)) return 1;
            const size_t k = of(e.op(0));
            if (k == 1) return 1;
            const numeric n = ex_to<numeric>(exponent);
            if (n > numeric(static_cast<long>(limit_))) return limit_ + 1;
            // C(k + n - 1, n) by C(k - 1 + i, i) = C(k - 2 + i, i - 1) (k - 1 + i) / i, in double: exact while it is
            // at most the limit (below 2^53), and stopped as soon as it is beyond.
            double c = 1;
            for (long i = 1; i <= n.to_long() && c <= static_cast<double>(limit_); ++i)
                c = std::round(c * static_cast<double>(k - 1 + static_cast<size_t>(i)) / static_cast<double>(i));
            return c > static_cast<double>(limit_) ? limit_ + 1 : static_cast<size_t>(c);
        }
        const bool sum = is_exactly_a<add>(e);
        size_t terms = sum ? 0 : 1;
        for (size_t i = 0; i < e.nops() && terms <= limit_; ++i) terms = sum ? terms + of(e.op(i)) : saturated(terms, of(e.op(i)));
        return std::min(terms, limit_ + 1);
    }
    size_t saturated(size_t a, size_t b) const { return b != 0 && a > limit_ / b ? limit_ + 1 : a * b; }

    size_t limit_;
    std::unordered_map<const void*, size_t> known_;
    std::vector<ex> alive_;
};

}  // namespace

size_t expanded_terms(const ex& e, size_t limit) { return ExpandedTerms(limit).of(e); }

size_t tree_size(const ex& e, size_t limit, Definitions definitions) { return TreeSize(limit, definitions).of(e); }

}  // namespace ctrlgen
