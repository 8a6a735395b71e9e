#include "lower/support.hpp"

#include "lower/block_lowering.hpp"
#include "symbolic/calculus.hpp"

#include <fmt/format.h>

namespace ctrlgen::lower {

using namespace GiNaC;

std::map<std::string, std::string> model_access(const Model& model) {
    std::map<std::string, std::string> a;
    for (const Parameter& p : model.parameters)
        if (!p.fold) a[p.name] = "p." + p.name;
    for (size_t i = 0; i < model.states.size(); ++i) a[model.states[i].name] = fmt::format("x[{}]", i);
    for (size_t i = 0; i < model.inputs.size(); ++i) a[model.inputs[i].name] = fmt::format("u[{}]", i);
    for (size_t i = 0; i < model.disturbances.size(); ++i) a[model.disturbances[i].name] = fmt::format("d[{}]", i);
    return a;
}

std::string shortest(double v) { return fmt::format("{}", v); }

std::set<std::string> model_parameters(const Model& model) {
    std::set<std::string> names;
    for (const Parameter& p : model.parameters) names.insert(p.name);
    return names;
}

lst folded_constants(const Model& model) {
    lst constants;
    for (const Parameter& p : model.parameters)
        if (p.fold) constants.append(p.symbol == exact_decimal(p.value));
    return constants;
}

std::map<std::string, double> spec_values(const Model& model, const Law* law) {
    std::map<std::string, double> values;
    for (const Parameter& p : model.parameters) values[p.name] = p.value;
    if (law)
        for (const LawParameter& p : law->parameters) values[p.name] = p.value;
    return values;
}

Block assignments(ExprPool& pool, const std::map<std::string, std::string>& access, const lst& constants,
                  const std::set<std::string>& parameters, const std::vector<Assignment>& targets,
                  const AssignmentOptions& options) {
    ExpressionGraph graph(access, constants, parameters, options.lowering);
    std::vector<int> roots;
    for (const Assignment& a : targets) roots.push_back(graph.add(a.value));
    LoweringBlock block(graph, pool);
    block.use_coefficients(options.coefficients);
    block.plan(roots);
    Block body;
    constexpr const char* kLocal = "const Scalar ";
    if (options.locals_read_later) {
        std::set<std::string> later;
        for (const Assignment& a : targets)
            if (a.target.rfind(kLocal, 0) == 0) later.insert(a.target.substr(13));
        block.print_later(later);
    }
    for (size_t i = 0; i < targets.size(); ++i) {
        const ExprId value = block.expression(roots[i]);
        for (Statement& t : block.take_statements()) body.push_back(std::move(t));
        const std::string& target = targets[i].target;
        if (target.rfind(kLocal, 0) == 0) {
            body.push_back(Statement::declare(Type::scalar(), target.substr(13), value));
            block.printed(target.substr(13));
        } else body.push_back(Statement::assign(place_of(target), value));
    }
    if (options.outside) *options.outside = graph.outside_float_range(options.values);
    if (options.operations) *options.operations = block.operations();
    if (options.coefficients) options.coefficients->finish(graph);
    return body;
}

Function coefficients_function(const CoefficientSet& coefficients, const ExprPool& pool, const std::vector<std::string>& outside) {
    Function compute;
    compute.name = "coefficients";
    compute.result = Type::record("Coefficients");
    compute.result_name = "k";
    compute.arguments = {{"p", Type::record("Params"), false, true}, {"c", Type::record("Gains"), false, true}};
    compute.body = coefficients.statements();
    for (Argument& a : compute.arguments) a.used = reads(pool, compute.body, a.name);
    compute.body.push_back(Statement::ret_named("k"));
    compute.outside_float = outside;
    compute.notes = {fmt::format("The {} parameter-only coefficients at p and c.", coefficients.size())};
    compute.operations = count_operations(pool, compute.body).total();
    return compute;
}

namespace {

bool expression_reads(const ExprPool& pool, ExprId id, const std::string& root) {
    const Expr& e = pool[id];
    if ((e.kind == Expr::Kind::read || e.kind == Expr::Kind::mode_index) && e.place.root == root) return true;
    for (ExprId a : e.args)
        if (expression_reads(pool, a, root)) return true;
    for (ExprId a : e.denominator)
        if (expression_reads(pool, a, root)) return true;
    return false;
}

}  // namespace

bool reads(const ExprPool& pool, const Block& block, const std::string& root) {
    for (const Statement& s : block) {
        if (s.value && expression_reads(pool, *s.value, root)) return true;
        for (ExprId a : s.args)
            if (expression_reads(pool, a, root)) return true;
        if (reads(pool, s.then_block, root) || reads(pool, s.else_block, root)) return true;
    }
    return false;
}

}  // namespace ctrlgen::lower
