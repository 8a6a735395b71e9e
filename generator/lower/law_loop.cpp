// The loop step() of a law with an estimator (Law::estimator): the
// observer's update() on this sample's measurement, then the law on the
// estimate, in one call, with the inputs in flight kept in a Loop record.
#include "lower/law_parts.hpp"

namespace ctrlgen::lower {

namespace {

Record loop_record(const Law& law, const Model& model) {
    const std::string& o = law.estimator;
    Record r{"Loop", {}, {"What the loop step() below keeps between calls: the law's memory, the observer's, the",
                          "inputs in flight and the last estimate. The caller owns it, one per loop."}, true};
    r.fields.push_back({"law", memory_type(law), std::nullopt, "the law's Memory", true, {}});
    r.fields.push_back({"estimator", Type::record("Memory").of_module(o), std::nullopt, "the observer's Memory", false, {}});
    r.fields.back().zeroed = true;
    const Type inputs = Type::vector(static_cast<int>(model.inputs.size()), "kInputs");
    r.fields.push_back({"applied", inputs, std::nullopt, "the input the plant received over the last period", true, {}});
    if (law.input_delay == 1)
        r.fields.push_back({"pending", inputs, std::nullopt, "the input computed last call, acting from this sample on", true, {}});
    r.fields.push_back({"estimate", Type::vector(static_cast<int>(model.states.size()), "kStates"), std::nullopt,
                        "the observer's last estimate of the state", true, {}});
    return r;
}

std::vector<Argument> loop_arguments(const LawContext& context, bool coefficients) {
    const std::string& o = context.law.estimator;
    std::vector<Argument> args;
    if (coefficients)
        args = {{"k", Type::record("Coefficients"), false, true}, {"ok", Type::record("Coefficients").of_module(o), false, true}};
    args.insert(args.end(), {{"p", Type::record("Params"), false, true}, {"c", Type::record("Gains"), false, true},
                             {"oc", Type::record("Gains").of_module(o), false, true},
                             {"y", Type::vector(static_cast<int>(context.law.estimator_measurements), "kMeasurements").of_module(o),
                              false, true}});
    if (context.tracks) args.push_back({"r", Type::record("Reference"), false, true});
    args.push_back({"loop", Type::record("Loop"), true, true});
    args.push_back({"dt", Type::scalar(), false, true});
    return args;
}

// The law's call on the estimate: step() with states, control() without (with k, their variants that read it).
ExprId law_call(const LawContext& context, ExprPool& pool, bool coefficients) {
    std::vector<ExprId> args{pool.root("p"), pool.root("c"), pool.read(Place{"estimate", "x", {}})};
    if (coefficients) args.insert(args.begin(), pool.root("k"));
    if (context.tracks) args.push_back(pool.root("r"));
    if (context.dynamic || context.law.remembers_mode) args.push_back(pool.read(Place{"loop", "law", {}}));
    if (context.dynamic) args.push_back(pool.root("dt"));
    return pool.invoke(context.dynamic ? "step" : "control", args);
}

// The loop step(); with `coefficients`, its variant taking the law's k and the observer's ok, computed ahead.
Function loop_step(const LawContext& context, ExprPool& pool, bool coefficients) {
    const Law& law = context.law;
    const std::string& o = law.estimator;
    Function f;
    f.name = "step";
    f.variant = coefficients ? "loop_coefficients" : "loop";
    f.result = Type::record("Control");
    f.result_name = "out";
    f.arguments = loop_arguments(context, coefficients);
    f.doc = coefficients ? "The loop step() with the law's coefficients k = coefficients(p, c) and the observer's ok = " + o +
                               "::coefficients(p, oc) computed ahead."
                         : "One period of the loop the firmware runs: the observer `" + o + "` updates its estimate from this sample's "
            "measurement y and the input the plant received over the last period, then the law computes u from the "
            "estimate (the current sample's). " +
            std::string(law.input_delay == 1 ? "u acts from the next sample on (input_delay = 1): the observer is given it then."
                                             : "u acts at once (input_delay = 0).") +
            " A fault of the observer (y not finite) is a fault of the loop: u zero, the law's memory as it was.";
    std::vector<ExprId> update_args{pool.root("p"), pool.root("oc"), pool.root("y"), pool.read(Place{"loop", "applied", {}}),
                                    pool.read(Place{"loop", "estimator", {}}), pool.root("dt")};
    if (coefficients) update_args.insert(update_args.begin(), pool.root("ok"));
    f.body.push_back(Statement::declare(Type::record("Estimate").of_module(o), "estimate", pool.invoke("update", update_args, o)));
    f.body.push_back(Statement::assign(Place{"loop", "estimate", {}}, pool.read(Place{"estimate", "x", {}})));
    Statement choice = Statement::if_then(pool.relation("==", pool.read(Place{"estimate", "mode", {}}), pool.mode_value("fault", o)),
                                          {Statement::call("fault", {pool.root("out")})});
    choice.then_block.back().own = true;
    choice.else_block.push_back(Statement::assign(Place{"out", "", {}}, law_call(context, pool, coefficients)));
    f.body.push_back(std::move(choice));
    if (law.input_delay == 1)
        f.body.push_back(Statement::assign(Place{"loop", "applied", {}}, pool.read(Place{"loop", "pending", {}})));
    f.body.push_back(Statement::assign(Place{"loop", law.input_delay == 1 ? "pending" : "applied", {}}, pool.read(Place{"out", "u", {}})));
    f.body.push_back(Statement::ret_named("out"));
    return f;
}

}  // namespace

void add_loop(const LawContext& context, Module& module) {
    module.uses.push_back(context.law.estimator);
    module.records.push_back(loop_record(context.law, context.model));
    module.functions.push_back(loop_step(context, module.expressions, false));
    module.functions.push_back(loop_step(context, module.expressions, true));
}

}  // namespace ctrlgen::lower
