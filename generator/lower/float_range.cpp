#include "lower/float_range.hpp"

#include <cmath>
#include <map>

namespace ctrlgen::lower {

namespace {

class ParameterParts {
public:
    ParameterParts(const Module& module, const Interpreter<double>::Bindings& values) : module_(module), values_(values) {}

    // Every node under the statements, operands before the node, each once.
    void visit(const Block& block) {
        for (const Statement& s : block) {
            if (s.value) visit(*s.value);
            for (ExprId a : s.args) visit(a);
            visit(s.then_block);
            visit(s.else_block);
        }
    }
    const std::vector<ExprId>& parameter_only() const { return found_; }

private:
    bool visit(ExprId id) {
        if (const auto it = only_.find(id); it != only_.end()) return it->second;
        const Expr& e = module_.expressions[id];
        bool only = true;
        for (ExprId a : e.args) only = visit(a) && only;
        for (ExprId a : e.denominator) only = visit(a) && only;
        if (e.kind == Expr::Kind::read || e.kind == Expr::Kind::mode_index) only = only && values_.count(e.place.root) > 0;
        if (e.kind == Expr::Kind::call) only = only && !own_function(e.name) && written_arguments(e.name).empty() && !integrates(e.name);
        only_[id] = only;
        if (only) found_.push_back(id);
        return only;
    }
    bool own_function(const std::string& name) const {
        for (const Function& f : module_.functions)
            if (f.name == name) return true;
        return false;
    }

    const Module& module_;
    const Interpreter<double>::Bindings& values_;
    std::map<ExprId, bool> only_;
    std::vector<ExprId> found_;
};

}  // namespace

std::vector<OutsideFloat> outside_float_range(const Module& module, const Function& f,
                                              const Interpreter<double>::Bindings& values) {
    return outside_float_range(module, f.body, values);
}

std::vector<OutsideFloat> outside_float_range(const Module& module, const Block& block,
                                              const Interpreter<double>::Bindings& values) {
    ParameterParts parts(module, values);
    parts.visit(block);
    const Interpreter<double> program(module);
    constexpr double largest = 3.4028234663852886e38, smallest_normal = 1.1754943508222875e-38;
    std::vector<OutsideFloat> found;
    for (ExprId id : parts.parameter_only()) {
        const Value<double> v = program.evaluate(id, values);
        if (v.kind != Type::Kind::scalar || std::isnan(v.number)) continue;
        const double magnitude = std::abs(v.number);
        if (magnitude > largest || (magnitude > 0 && magnitude < smallest_normal)) found.push_back({id, v.number});
    }
    return found;
}

}  // namespace ctrlgen::lower
