#include "symbolic/expression_size.hpp"

#include "symbolic/definition.hpp"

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

}  // namespace

size_t tree_size(const ex& e, size_t limit, Definitions definitions) { return TreeSize(limit, definitions).of(e); }

}  // namespace ctrlgen
