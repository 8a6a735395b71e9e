// Linearization with respect to flat outputs (Mystkowski et al. 2017, section
// 3.2.2, eqs. (29)-(37)): i/o linearization of outputs whose relative degrees
// sum to n, so there are no zero dynamics. Where two choices of flat outputs
// have different singular sets ((32) needs x4 != 0, (36) needs x3 != 0), one
// switched law selects, with hysteresis, the alternative farther from its
// singular set; a regularized band covers the states near both.
#include "analysis/flatness.hpp"
#include "spec/parse.hpp"
#include "symbolic/calculus.hpp"
#include "symbolic/canonical.hpp"
#include "symbolic/function_algebra.hpp"
#include "synthesis/extended_law.hpp"
#include "synthesis/linearizing.hpp"
#include "synthesis/methods.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// One choice of flat outputs with its derivation and its singular factors.
struct Alternative {
    std::vector<std::string> texts;
    Derivation derivation;
    std::vector<ex> parts;  // det A vanishes where one of them is 0 (the singular set's parts)
    ex factor;              // the first part, 0 when there is none: what the switching measures
    const Value* row = nullptr;
};

std::string parts_text(const std::vector<ex>& parts) {
    std::string out;
    for (const ex& p : parts) out += (out.empty() ? "" : ", ") + to_text(p);
    return out;
}

std::string joined(const std::vector<std::string>& parts) {
    std::string s;
    for (const auto& p : parts) s += (s.empty() ? "" : ", ") + p;
    return s;
}

// e or -e, whichever has the shorter (then the smaller) canonical text: a
// part's sign decides how the band law is printed (side(2 b x2 - k) or
// side(k - 2 b x2)), and GiNaC's term order must not.
ex with_canonical_sign(const ex& e) {
    const ex minus = (-e).expand();
    const std::string a = to_text(e), b = to_text(minus);
    return b.size() < a.size() || (b.size() == a.size() && b < a) ? minus : e;
}

// The alternative with flat outputs `outputs` (their texts for messages).
Alternative make_alternative(const ControllerKeys& keys, const Value& row, size_t index, const std::vector<ex>& outputs,
                             std::vector<std::string> texts) {
    const Model& model = keys.model();
    Alternative a;
    a.texts = std::move(texts);
    std::vector<std::string> names;
    for (size_t i = 0; i < outputs.size(); ++i) names.push_back(fmt::format("flat{}", i + 1));
    a.derivation = derive(model, names, outputs);
    const std::string which = fmt::format("alternative {} ({})", index + 1, joined(a.texts));
    int sum = 0;
    for (size_t i = 0; i < a.derivation.outputs.size(); ++i) {
        const auto& o = a.derivation.outputs[i];
        if (!o.relative_degree) keys.fail(row, "alternatives", which + ": `" + a.texts[i] + "` " + o.diagnostic);
        sum += *o.relative_degree;
    }
    if (sum != static_cast<int>(model.states.size()))
        keys.fail(row, "alternatives", fmt::format("{} is not a set of flat outputs: the relative degrees sum to {}, not n = {}",
                                                   which, sum, model.states.size()));
    if (a.derivation.decoupling.singular_everywhere) keys.fail(row, "alternatives", which + ": " + a.derivation.decoupling.diagnostic);
    // Several parts: a single alternative holds each where it is near; the
    // switching between two measures one factor (checked once both are read).
    constexpr size_t most_parts = 3;  // 2^3 - 1 band modes
    const auto& set = a.derivation.decoupling.singular_set;
    if (set.size() > most_parts)
        keys.fail(row, "alternatives", fmt::format("{}: the singular set has {} parts, more than the {} a band law holds", which,
                                                   set.size(), most_parts));
    for (const SingularFactor& f : set) a.parts.push_back(set.size() > 1 ? with_canonical_sign(f.factor) : f.factor);
    a.factor = set.empty() ? ex(0) : set[0].factor;
    a.row = &row;
    return a;
}

// An alternative the spec writes: an array of expressions, one per input.
Alternative read_alternative(const ControllerKeys& keys, const Value& row, size_t index) {
    const Model& model = keys.model();
    if (row.kind != Value::Kind::array || row.items.size() != model.inputs.size())
        keys.fail(row, "alternatives", fmt::format("each alternative is an array of {} flat outputs (one per input)", model.inputs.size()));
    std::vector<std::string> texts;
    std::vector<ex> outputs;
    for (const Value& item : row.items) {
        texts.push_back(keys.string(item, "alternatives"));
        outputs.push_back(parse_expression(model, texts.back(), item.where, keys.owner() + ": key `alternatives`"));
    }
    return make_alternative(keys, row, index, outputs, texts);
}

// Without `alternatives`: the valid flat outputs the flatness analysis
// finds, at most two, in the order it finds them.
std::vector<Alternative> proposed_alternatives(const ControllerKeys& keys, const FlatnessAnalysis& analysis,
                                              std::vector<ReportItem>& report) {
    if (!analysis.static_feedback_linearizable)
        keys.fail("no `alternatives` given, and the flatness analysis finds no flat outputs: " + analysis.diagnostic);
    std::vector<Alternative> found;
    for (const FlatOutputCandidate& c : analysis.candidates) {
        if (!c.valid || c.outputs.empty() || found.size() == 2) continue;
        std::vector<std::string> texts;
        for (const ex& y : c.outputs) texts.push_back(to_text(y));
        found.push_back(make_alternative(keys, keys.request().keys, found.size(), c.outputs, texts));
    }
    if (found.empty()) keys.fail("no `alternatives` given, and no candidate of the flatness analysis integrates to flat outputs");
    std::string list;
    for (const Alternative& a : found) list += (list.empty() ? "(" : ", (") + joined(a.texts) + ")";
    report.push_back({"No `alternatives` in the spec: the flatness analysis proposed " + list + ".", {}});
    return found;
}

// u with every part held at +-epsilon (regularized() part by part).
std::optional<ex> held_at_edge(ex u, const std::vector<ex>& parts, const ex& epsilon) {
    for (const ex& part : parts) {
        const std::optional<ex> held = regularized(u, part, epsilon);
        if (!held) return std::nullopt;
        u = *held;
    }
    return u;
}

// N = u * (product of the parts), tidied, when it is free of denominators
// in x: u = N / product is the form the band holds part by part, also where
// the determinant the derivation keeps is not literally that product
// (theta (b x2 + c x1 x3 - k) + b theta x2 - c theta x1 x3 is theta (2 b x2 -
// k)). tidy() is canonical, so N does not depend on the sign GiNaC's term
// order gave det A. Empty when u times the parts still divides by x.
std::optional<ex> over_parts(const ex& u, const Alternative& a, const lst& states) {
    ex product = 1;
    for (const ex& p : a.parts) product *= p;
    const ex numerator = tidy(u * product);
    if (depends_on(numerator.numer_denom().op(1), states)) return std::nullopt;
    return numerator;
}

// The band modes of alternative `index`: one per non-empty subset of its
// singular set's parts, larger subsets first (near two parts at once both are
// held), each holding its parts at +-epsilon where the law divides by them.
// One part: the one mode a<index>_band.
std::vector<Mode> band_modes(const ControllerKeys& keys, const Value& rows, const Alternative& a, size_t index,
                             const std::vector<ex>& distances, const ex& epsilon, const std::vector<ex>& u) {
    const std::vector<ex> parts = a.parts.size() > 1 ? a.parts : std::vector<ex>{a.factor};
    std::vector<std::vector<size_t>> subsets;
    for (unsigned mask = 1; mask < (1u << parts.size()); ++mask) {
        std::vector<size_t> s;
        for (size_t p = 0; p < parts.size(); ++p)
            if (mask & (1u << p)) s.push_back(p);
        subsets.push_back(s);
    }
    std::stable_sort(subsets.begin(), subsets.end(), [](const auto& l, const auto& r) {
        return l.size() != r.size() ? l.size() > r.size() : l < r;
    });
    std::vector<Mode> modes;
    for (const std::vector<size_t>& s : subsets) {
        Mode band{fmt::format("a{}_band", index + 1), {}, u, ""};
        std::vector<ex> held_parts;
        for (size_t p : s) {
            if (parts.size() > 1) band.name += fmt::format("_{}", p + 1);
            band.guards.push_back(distances[p] <= epsilon);
            held_parts.push_back(parts[p]);
        }
        band.doc = "flat outputs (" + joined(a.texts) + "), " + parts_text(held_parts) + " held at +-epsilon";
        for (ex& out : band.outputs) {
            // Several parts: the law over their product, each part in S put
            // at the edge by construction: the form, and its value on a part,
            // do not depend on the sign GiNaC's term order keeps a part in.
            std::optional<ex> held;
            if (a.parts.size() > 1)
                if (const std::optional<ex> numerator = over_parts(out, a, keys.model().state_symbols())) {
                    ex denominator = 1;
                    for (size_t p = 0; p < parts.size(); ++p)
                        denominator *= std::find(s.begin(), s.end(), p) != s.end() ? epsilon * side(parts[p]) : parts[p];
                    held = *numerator / denominator;
                }
            if (!held) held = held_at_edge(out, held_parts, epsilon);
            if (!held)
                keys.fail(rows, "alternatives", "the law of (" + joined(a.texts) + ") divides by " + parts_text(held_parts) +
                                                    " in a form the band cannot hold");
            out = *held;
        }
        modes.push_back(band);
    }
    return modes;
}

// Flat outputs that need a prolongation of the inputs (the PVTOL's centre of
// oscillation): one alternative, whose dynamic extension the law is designed on.
Law extended_flat_law(const ControllerKeys& keys, Analyses& analyses) {
    const Model& model = keys.model();
    const Value* rows = keys.get("alternatives");
    if (!rows || rows->kind != Value::Kind::array || rows->items.size() != 1)
        keys.fail(rows ? *rows : *keys.get("dynamic_extension"), rows ? "alternatives" : "dynamic_extension",
                  "dynamic_extension = true needs `alternatives` with one choice of flat outputs (the extension is built for them)");
    const Value& row = rows->items[0];
    if (row.kind != Value::Kind::array || row.items.size() != model.inputs.size())
        keys.fail(row, "alternatives", fmt::format("each alternative is an array of {} flat outputs (one per input)", model.inputs.size()));
    std::vector<std::string> names;
    std::vector<ex> outputs;
    for (const Value& item : row.items) {
        names.push_back(keys.string(item, "alternatives"));
        outputs.push_back(parse_expression(model, names.back(), item.where, keys.owner() + ": key `alternatives`"));
    }
    Analyses::Extended& extended = analyses.dynamic_extension(names, outputs);
    // A singular set needs this method's band, whose modes the extension's integrators cannot follow.
    if (extended.analyses && !extended.analyses->derivation().decoupling.singular_set.empty()) {
        std::string set;
        for (const SingularFactor& f : extended.analyses->derivation().decoupling.singular_set) set += (set.empty() ? "" : ", ") + f.description;
        keys.fail(*keys.get("dynamic_extension"), "dynamic_extension",
                  "the extended law of these flat outputs is singular where " + set +
                      ", and flat_linearization needs a `singular_band` there, which the extension's integrators cannot follow "
                      "(they read one new input in every mode): declare the flat outputs as [[output]]s and use io_linearization "
                      "with dynamic_extension = true, which runs the same law without a band");
    }
    return extended_law(keys, extended, &flat_linearization);
}

// The alternatives the law switches between: the spec's `alternatives` (one or
// two), or the analysis' proposals (said in `proposals`). `rows` is where a
// message about the alternatives together points: the key, or the controller.
struct ChosenAlternatives {
    std::vector<Alternative> alternatives;
    const Value* rows = nullptr;
};
ChosenAlternatives chosen_alternatives(const ControllerKeys& keys, Analyses& analyses, std::vector<ReportItem>& proposals) {
    ChosenAlternatives chosen;
    chosen.rows = keys.get("alternatives");
    const Value* rows = chosen.rows;
    std::vector<Alternative>& alternatives = chosen.alternatives;
    if (rows) {
        if (rows->kind != Value::Kind::array || rows->items.empty() || rows->items.size() > 2)
            keys.fail(*rows, "alternatives", "one or two choices of flat outputs (arrays of expressions)");
        for (size_t i = 0; i < rows->items.size(); ++i) alternatives.push_back(read_alternative(keys, rows->items[i], i));
    } else {
        alternatives = proposed_alternatives(keys, analyses.flatness(), proposals);
        chosen.rows = rows = &keys.request().keys;
    }
    if (alternatives.size() > 1)
        for (const Alternative& a : alternatives)
            if (a.parts.size() > 1) {
                std::string parts;
                for (const auto& f : a.derivation.decoupling.singular_set) parts += (parts.empty() ? "" : ", ") + f.description;
                keys.fail(*a.row, "alternatives", "alternative (" + joined(a.texts) + "): the singular set has several parts (" +
                                                      parts + "); the switching uses one");
            }
    for (const Alternative& a : alternatives)
        for (size_t i = 0; i < a.derivation.outputs.size(); ++i)
            if (*a.derivation.outputs[i].relative_degree != *alternatives[0].derivation.outputs[i].relative_degree)
                keys.fail(*rows, "alternatives", "the alternatives' flat outputs must have the same relative degrees, position by position (the gains are shared)");
    return chosen;
}

// The band: every alternative's factor held at epsilon near its singular set.
// `singular_band.epsilon` as the law's parameter, or nothing when the key is
// absent, which only alternatives without a singular set may leave out.
std::optional<LawParameter> singular_band(const ControllerKeys& keys, const std::vector<Alternative>& alternatives, Law& law) {
    const Model& model = keys.model();
    std::optional<LawParameter> epsilon;
    if (const Value* table = keys.get("singular_band")) {
        keys.check_table(*table, "singular_band", {"epsilon"});
        const Value* e = table->find("epsilon");
        if (!e) keys.fail(*table, "singular_band", "missing key `epsilon`");
        const double value = keys.number(*e, "singular_band.epsilon");
        if (!(value > 0)) keys.fail(*e, "singular_band.epsilon", "must be positive");
        // In the spec's terms: the factor each alternative's band measures.
        std::string meanings;
        for (size_t i = 0; i < alternatives.size(); ++i)
            if (!alternatives[i].factor.is_zero())
                meanings += fmt::format("{}alternative {}: {}", meanings.empty() ? "" : "; ", i + 1,
                                        band_meaning(model, alternatives[i].factor, value));
        epsilon = LawParameter{"epsilon", realsymbol("epsilon"), value,
                               "half-width of the band around each alternative's singular set" +
                                   (meanings.empty() ? std::string() : " (" + meanings + ")")};
        law.parameters.push_back(*epsilon);
        if (!meanings.empty()) law.report.push_back({"Singular band: " + meanings + ".", {}});
    } else {
        for (const Alternative& a : alternatives)
            if (!a.factor.is_zero())
                keys.fail("needs a `singular_band` with `epsilon`: the alternatives are singular where " + parts_text(a.parts) +
                          " = 0, and near both singular sets at once no alternative is defined");
    }
    return epsilon;
}

// Distances from the singular sets, as signals of the law, per alternative;
// the law selects the larger one. An alternative with several parts (then the
// only one) has one per part.
std::vector<std::vector<ex>> distance_signals(const Model& model, const std::vector<Alternative>& alternatives, Law& law) {
    std::vector<std::vector<ex>> distances;
    for (size_t i = 0; i < alternatives.size(); ++i) {
        const Alternative& a = alternatives[i];
        distances.emplace_back();
        const std::vector<ex> measured = a.parts.size() > 1 ? a.parts : std::vector<ex>{a.factor};
        for (size_t p = 0; p < measured.size(); ++p) {
            const std::string name = measured.size() > 1 ? fmt::format("distance_a{}_{}", i + 1, p + 1) : fmt::format("distance_a{}", i + 1);
            law.signals.push_back({name, realsymbol(name), abs(measured[p]),
                                   "|" + band_factor_text(model, measured[p]) + "|: how far alternative " + std::to_string(i + 1) + " is from " +
                                       (measured.size() > 1 ? "part " + std::to_string(p + 1) + " of " : "") + "its singular set"});
            distances.back().push_back(law.signals.back().symbol);
        }
    }
    return distances;
}

// Each alternative's modes (its bands, then its regular law), derived once;
// the switching only adds guards.
std::vector<std::vector<Mode>> alternative_modes(const ControllerKeys& keys, const Value& rows,
                                                 const std::vector<Alternative>& alternatives,
                                                 const std::vector<std::vector<LawParameter>>& alpha,
                                                 const std::vector<std::vector<ex>>& distances,
                                                 const std::optional<LawParameter>& epsilon, const Law& law) {
    std::vector<std::vector<Mode>> modes_of;
    for (size_t i = 0; i < alternatives.size(); ++i) {
        const Alternative& a = alternatives[i];
        const matrix v = new_inputs(a.derivation, alpha, law.references);
        const std::vector<ex> u = linearizing_inputs(a.derivation, v);
        std::vector<Mode> modes;
        if (epsilon && !a.factor.is_zero()) modes = band_modes(keys, rows, a, i, distances[i], epsilon->symbol, u);
        modes.push_back({fmt::format("a{}", i + 1), {}, u, "flat outputs (" + joined(a.texts) + ")"});
        modes_of.push_back(modes);
    }
    return modes_of;
}

// For the handover inside a band: an alternative whose own law drives its
// singular factor towards zero is about to divide by it (for the bearing: the
// force must change sign, the other coil has to take over). Per alternative
// the signal factor * d/dt factor under its band law; they are computed only
// inside a band: signals outside the Output.
std::vector<ex> heading_signals(const Model& model, const std::vector<Alternative>& alternatives,
                                const std::vector<std::vector<Mode>>& modes_of, Law& law) {
    std::vector<ex> heading;
    for (size_t i = 0; i < 2; ++i) {
        const Alternative& a = alternatives[i];
        const Mode& band = modes_of[i].front();
        ex rate_of_factor = 0;
        for (size_t k = 0; k < model.states.size(); ++k) {
            ex rate = model.f(static_cast<unsigned>(k), 0);
            for (size_t j = 0; j < model.inputs.size(); ++j)
                rate += model.g(static_cast<unsigned>(k), static_cast<unsigned>(j)) * band.outputs[j];
            rate_of_factor += derivative(a.factor, ex_to<symbol>(model.states[k].symbol)) * rate;
        }
        const std::string name = fmt::format("heading_a{}", i + 1);
        law.signals.push_back({name, realsymbol(name), simplify_nonsmooth(a.factor * rate_of_factor),
                               to_text(a.factor) + " d/dt " + to_text(a.factor) + " under the band law of alternative " +
                                   std::to_string(i + 1) + ": negative when it heads into its singular set",
                               false});
        heading.push_back(law.signals.back().symbol);
    }
    return heading;
}

// Two alternatives: the law remembers its mode and selects alternative 1 by
// distance with hysteresis (the active alternative's distance counts
// `hysteresis` times, so a switch needs the other one to be that much farther
// from its set), or, inside a band, by handover.
void add_switching(const ControllerKeys& keys, const std::vector<Alternative>& alternatives,
                   const std::vector<std::vector<Mode>>& modes_of, const std::optional<LawParameter>& epsilon, Law& law) {
    const Value* h = keys.get("hysteresis");
    const double ratio = h ? keys.number(*h, "hysteresis") : 2.0;
    if (h && !(ratio >= 1)) keys.fail(*h, "hysteresis", "must be at least 1 (1: no hysteresis)");
    LawParameter hysteresis{"hysteresis", realsymbol("hysteresis"), ratio, "a switch needs the other alternative this many times farther from its singular set"};
    law.parameters.push_back(hysteresis);
    law.remembers_mode = true;
    const ex distance1 = law.signals[0].symbol, distance2 = law.signals[1].symbol, ratio_symbol = hysteresis.symbol;
    // Modes of alternative 1 come first: the previous mode was one of them when its index is below theirs.
    const ex was_first = law.previous_mode < static_cast<long>(modes_of[0].size());
    const ex was_second = law.previous_mode >= static_cast<long>(modes_of[0].size());
    Decision select{"select_a1", realsymbol("select_a1"), {}, "alternative 1, by distance with hysteresis, or by handover inside a band"};
    if (!epsilon) {
        select.clauses = {{was_first, ratio_symbol * distance1 >= distance2}, {was_second, distance1 >= ratio_symbol * distance2}};
    } else {
        // An alternative heading into its set hands over to the other one if
        // that one's band law drives its factor away from zero.
        const std::vector<ex> heading = heading_signals(keys.model(), alternatives, modes_of, law);
        // Outside the active alternative's band the distances decide, with
        // hysteresis; inside it only the handover (the distances there are
        // both tiny and would chatter).
        const ex eps = epsilon->symbol;
        select.clauses = {
            {was_first, distance1 > eps, ratio_symbol * distance1 >= distance2},
            {was_first, distance1 <= eps, heading[0] >= 0},  // not heading into its set: keep
            {was_first, distance1 <= eps, heading[1] < 0},   // the other could not take over: keep
            {was_second, distance2 > eps, distance1 >= ratio_symbol * distance2},
            {was_second, distance2 <= eps, heading[1] < 0, heading[0] >= 0},  // hand over to alternative 1
        };
    }
    law.decisions.push_back(select);
    const ex select_first = is_true(select);
    for (Mode m : modes_of[0]) {
        m.guards.insert(m.guards.begin(), select_first);
        law.modes.push_back(m);
    }
    law.initial_mode = law.modes.size() - 1;
    for (const Mode& m : modes_of[1]) law.modes.push_back(m);
    law.modes.back().guards.clear();
    law.report.push_back({fmt::format("The law switches between the alternatives ({}) and ({}) by their distance from their singular "
                                      "sets, with hysteresis {}: while alternative 1 is active, alternative 2 takes over when "
                                      "|{}| > {} |{}|, and back symmetrically. Inside its band only a handover "
                                      "switches: an alternative whose law drives its singular factor towards zero hands over to "
                                      "the other if that one's band law drives its own factor away from zero (the bearing's force "
                                      "changes sign: the other coil takes over).",
                                      joined(alternatives[0].texts), joined(alternatives[1].texts), ratio,
                                      to_text(alternatives[1].factor), ratio, to_text(alternatives[0].factor)),
                          {}});
}

}  // namespace

// The phases: the alternatives, the gains and tracking they share, the band,
// the distances, each alternative's modes, and (with two) the switching.
Law flat_linearization(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    const ControllerKeys keys(model, request,
                              {"alternatives", "gains", "poles", "hysteresis", "singular_band", "tracking", "zero_dynamics", "dynamic_extension"});
    if (keys.flag("dynamic_extension")) return extended_flat_law(keys, analyses);
    std::vector<ReportItem> proposals;
    const ChosenAlternatives chosen = chosen_alternatives(keys, analyses, proposals);
    const std::vector<Alternative>& alternatives = chosen.alternatives;

    Law law;
    law.name = request.name;
    law.method = request.method;
    law.doc = "linearization with respect to flat outputs, switching between " + std::to_string(alternatives.size()) + " choice" +
              (alternatives.size() > 1 ? "s" : "");
    for (const State& s : model.states) law.measurements.push_back(s);
    for (const Variable& u : model.inputs) law.plant_inputs.push_back(u.name);
    law.report = proposals;

    const auto alpha = gain_parameters(alternatives[0].derivation, read_gains(keys, alternatives[0].derivation, law.report));
    for (const auto& row : alpha) law.parameters.insert(law.parameters.end(), row.begin(), row.end());
    // One reference per flat-output position, whichever alternative is active
    // (their relative degrees agree position by position).
    read_tracking(keys, alternatives[0].derivation, law);

    const std::optional<LawParameter> epsilon = singular_band(keys, alternatives, law);
    law.accepts_unstable_zero_dynamics = keys.accepts_unstable_zero_dynamics();
    for (const Alternative& a : alternatives)
        law.held_outputs.push_back({"flat outputs (" + joined(a.texts) + ")", a.derivation.zero_dynamics, epsilon ? a.factor : ex(0),
                                    epsilon ? epsilon->value : 0.0});
    const std::vector<std::vector<ex>> distances = distance_signals(model, alternatives, law);
    const std::vector<std::vector<Mode>> modes_of = alternative_modes(keys, *chosen.rows, alternatives, alpha, distances, epsilon, law);
    if (alternatives.size() == 1) {
        law.modes = modes_of[0];
        return law;
    }
    add_switching(keys, alternatives, modes_of, epsilon, law);
    return law;
}

}  // namespace ctrlgen
