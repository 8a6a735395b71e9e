#include "passes/factor_sums.hpp"

#include "symbolic/canonical.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/zero_test.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <optional>
#include <tuple>

namespace ctrlgen {

using namespace GiNaC;

namespace {

// Sums of more terms than this are left as they are: the pairs of a sum
// grow with the square of its terms, and a law's sums that share pairs of
// terms (per force, per velocity) are short.
constexpr size_t kMaxTerms = 48;
// At most this many sums named per law: each round rereads every sum.
constexpr int kMaxRounds = 64;

bool free_of_work(const ex& e, const std::set<std::string>& parameters) {
    if (is_a<numeric>(e) || is_a<constant>(e)) return true;
    if (is_exactly_a<definition>(e)) return false;
    if (is_a<symbol>(e)) return parameters.count(ex_to<symbol>(e).get_name()) > 0;
    for (size_t i = 0; i < e.nops(); ++i)
        if (!free_of_work(e.op(i), parameters)) return false;
    return true;
}

bool is_unit(const ex& c) { return is_a<numeric>(c) && (c.is_equal(1) || c.is_equal(-1)); }

// A term of a sum: its coefficient (numbers and parameters) times the rest.
struct SumTerm {
    ex coefficient, rest;
};

SumTerm split(const ex& term, const std::set<std::string>& parameters) {
    if (free_of_work(term, parameters)) return {term, 1};
    if (!is_a<mul>(term)) return {1, term};
    ex coefficient = 1, rest = 1;
    for (size_t i = 0; i < term.nops(); ++i) (free_of_work(term.op(i), parameters) ? coefficient : rest) *= term.op(i);
    return {coefficient, rest};
}

// Canonical texts, computed once per expression (a pass rereads every sum each round).
using Texts = std::map<ex, std::string, ex_is_less>;

const std::string& text_of(Texts& texts, const ex& e) {
    auto it = texts.find(e);
    if (it == texts.end()) it = texts.emplace(e, to_text(e)).first;
    return it->second;
}

// A term with the sign of its rest the one its canonical text has without a
// leading minus: GiNaC gives a sum inside a product the sign its term order
// prefers (a + b or -a - b, the coefficient taking the other), which follows
// the run; the canonical printer does not.
SumTerm signed_split(const ex& term, const std::set<std::string>& parameters, Texts& texts) {
    SumTerm t = split(term, parameters);
    if (text_of(texts, t.rest).rfind('-', 0) == 0) t.rest = -t.rest, t.coefficient = -t.coefficient;
    return t;
}

// The terms of a sum that do work of their own (their rest a product, a
// power, a call: not a lone quantity, which the printer regroups with the
// neighbouring terms it expands, so that naming a sum of lone quantities
// gained nothing: adaptive_track 73 -> 75 operations), those with one rest
// merged (a x + b x is (a + b) x: the printer computes it so).
std::vector<SumTerm> terms_of(const ex& sum, const std::set<std::string>& parameters, Texts& texts) {
    std::vector<SumTerm> terms;
    for (size_t i = 0; i < sum.nops(); ++i) {
        const SumTerm raw = split(sum.op(i), parameters);
        if (free_of_work(raw.rest, parameters) || is_a<symbol>(raw.rest) || is_exactly_a<definition>(raw.rest)) continue;
        const SumTerm t = signed_split(sum.op(i), parameters, texts);
        const auto same = std::find_if(terms.begin(), terms.end(), [&](const SumTerm& u) { return u.rest.is_equal(t.rest); });
        if (same == terms.end())
            terms.push_back(t);
        else
            same->coefficient += t.coefficient;
    }
    return terms;
}

// Where the law computes an expression: a signal's, or a mode's output.
struct Site {
    ex* expression;
    long signal;         // index into law.signals, -1 for a mode's output
    std::string reader;  // the signal's name, or the input's
};

std::vector<Site> sites_of(Law& law) {
    std::vector<Site> sites;
    // A signal not in the Output is printed inlined into its readers, where a sum named in it would not stay shared.
    for (size_t i = 0; i < law.signals.size(); ++i)
        if (law.signals[i].in_output) sites.push_back({&law.signals[i].expr, static_cast<long>(i), law.signals[i].name});
    for (Mode& mode : law.modes)
        for (size_t k = 0; k < mode.outputs.size(); ++k)
            sites.push_back({&mode.outputs[k], -1, k < law.plant_inputs.size() ? law.plant_inputs[k] : "u"});
    return sites;
}

// A pair of terms in one sum, in the order the candidate names them.
struct Occurrence {
    size_t site;
    ex a_coefficient, b_coefficient;
};

// A pair of terms that sums share in one ratio: t_a + ratio t_b.
struct Candidate {
    ex a, b, ratio;
    std::vector<Occurrence> occurrences;
    int saving = 0;
    std::string a_text, b_text, ratio_text;
};

using ExPair = std::pair<ex, ex>;
struct ExPairLess {
    bool operator()(const ExPair& x, const ExPair& y) const {
        const int first = x.first.compare(y.first);
        return first != 0 ? first < 0 : x.second.compare(y.second) < 0;
    }
};

// Every pair of terms (rests distinct, not free) of every sum, grouped by
// the two rests; the group's order is GiNaC's, so only membership is used.
std::map<ExPair, std::vector<Occurrence>, ExPairLess> pairs_of(const std::vector<Site>& sites, const std::set<std::string>& parameters,
                                                                 Texts& texts) {
    std::map<ExPair, std::vector<Occurrence>, ExPairLess> groups;
    for (size_t s = 0; s < sites.size(); ++s) {
        const ex& e = *sites[s].expression;
        if (!is_a<add>(e) || e.nops() > kMaxTerms) continue;
        const std::vector<SumTerm> terms = terms_of(e, parameters, texts);
        for (size_t i = 0; i < terms.size(); ++i)
            for (size_t j = i + 1; j < terms.size(); ++j) {
                if (terms[i].rest.is_equal(terms[j].rest)) continue;
                const bool in_order = terms[i].rest.compare(terms[j].rest) < 0;
                const SumTerm &a = in_order ? terms[i] : terms[j], &b = in_order ? terms[j] : terms[i];
                groups[{a.rest, b.rest}].push_back({s, a.coefficient, b.coefficient});
            }
    }
    return groups;
}

int pair_cost(const Occurrence& o, const ex& a, const ex& b, const std::set<std::string>& parameters) {
    return multiplications(o.a_coefficient * a, parameters) + multiplications(o.b_coefficient * b, parameters);
}

// A ratio of two of the law's numbers may leave double's range, which the
// checks of the law's numbers (generated_numbers.hpp) did not see: such a
// pair stays as it is.
bool printable_ratio(const ex& ratio) {
    if (!is_a<numeric>(ratio)) return true;
    const numeric& r = ex_to<numeric>(ratio);
    if (!r.is_real()) return false;
    const double magnitude = std::abs(r.to_double());
    return magnitude > 1e-300 && magnitude < 1e300;
}

// The candidates of one group: its occurrences split by their ratio (the
// zero test decides equal ratios), each scored by the multiplications it
// removes: every occurrence's two products become one, c_a S, and S costs
// t_a + r t_b once.
void score_group(const ExPair& rests, const std::vector<Occurrence>& occurrences, const std::set<std::string>& parameters,
                 Texts& texts, std::vector<Candidate>& out) {
    std::string a_text = text_of(texts, rests.first), b_text = text_of(texts, rests.second);
    const bool swap = b_text < a_text;
    const ex a = swap ? rests.second : rests.first, b = swap ? rests.first : rests.second;
    if (swap) std::swap(a_text, b_text);
    std::vector<Candidate> clusters;
    for (Occurrence o : occurrences) {
        if (swap) std::swap(o.a_coefficient, o.b_coefficient);
        const ex ratio = o.b_coefficient / o.a_coefficient;
        auto same = [&](const Candidate& c) { return vanishes(c.ratio - ratio); };
        auto it = std::find_if(clusters.begin(), clusters.end(), same);
        if (it == clusters.end()) it = clusters.insert(clusters.end(), Candidate{a, b, ratio, {}, 0, a_text, b_text, ""});
        if (it->occurrences.empty() || it->occurrences.back().site != o.site) it->occurrences.push_back(o);
    }
    const symbol S("S");
    for (Candidate& c : clusters) {
        if (c.occurrences.size() < 2 || !printable_ratio(c.ratio)) continue;
        c.saving = -multiplications(c.a + c.ratio * c.b, parameters);
        for (const Occurrence& o : c.occurrences)
            c.saving += pair_cost(o, c.a, c.b, parameters) - multiplications(o.a_coefficient * S, parameters);
        if (c.saving <= 0) continue;
        c.ratio_text = to_text(c.ratio);
        out.push_back(c);
    }
}

// The best candidate: most multiplications removed, then by the canonical texts.
std::optional<Candidate> best_candidate(const std::vector<Site>& sites, const std::set<std::string>& parameters, Texts& texts) {
    std::vector<Candidate> candidates;
    for (const auto& [rests, occurrences] : pairs_of(sites, parameters, texts)) {
        size_t distinct = 0;
        for (size_t i = 0; i < occurrences.size(); ++i) distinct += i == 0 || occurrences[i].site != occurrences[i - 1].site;
        if (distinct >= 2) score_group(rests, occurrences, parameters, texts, candidates);
    }
    if (candidates.empty()) return std::nullopt;
    auto order = [](const Candidate& x, const Candidate& y) {
        return std::make_tuple(-x.saving, x.a_text, x.b_text, x.ratio_text) < std::make_tuple(-y.saving, y.a_text, y.b_text, y.ratio_text);
    };
    return *std::min_element(candidates.begin(), candidates.end(), order);
}

// A name after the first reader that neither the law nor `reserved` has.
std::string new_name(const Law& law, const std::set<std::string>& reserved, const std::string& reader) {
    std::set<std::string> taken = reserved;
    for (const Signal& s : law.signals) taken.insert(s.name);
    for (const LawParameter& p : law.parameters) taken.insert(p.name);
    for (const ControllerState& z : law.states) taken.insert(z.name);
    for (const Variable& y : law.measurements) taken.insert(y.name);
    for (const Decision& d : law.decisions) taken.insert(d.name);
    for (const std::string& u : law.plant_inputs) taken.insert(u);
    for (int k = 1;; ++k)
        if (const std::string name = fmt::format("{}_sum{}", reader, k); !taken.count(name)) return name;
}

// Each occurrence's sum reads c_a S for c_a t_a + c_b t_b; S goes before its first reader.
void apply(Law& law, const Candidate& c, const std::set<std::string>& parameters, const std::set<std::string>& reserved, Texts& texts) {
    std::vector<Site> sites = sites_of(law);
    const Site& first = sites[c.occurrences.front().site];
    const std::string name = new_name(law, reserved, first.reader);
    const realsymbol S(name);
    std::vector<std::string> readers;
    for (const Occurrence& o : c.occurrences) {
        ex& e = *sites[o.site].expression;
        ex rebuilt = o.a_coefficient * S;
        for (size_t i = 0; i < e.nops(); ++i) {
            const ex rest = signed_split(e.op(i), parameters, texts).rest;
            if (!rest.is_equal(c.a) && !rest.is_equal(c.b)) rebuilt += e.op(i);
        }
        e = rebuilt;
        readers.push_back(sites[o.site].reader);
    }
    const ex sum = c.a + c.ratio * c.b;
    // What it sums, where that is short enough to read in a comment.
    const std::string text = to_text(sum);
    const std::string what = text.size() <= 60 ? text + ", a sum" : "a sum";
    Signal signal{name, S, sum, fmt::format("{} that {} share (factor_sums)", what, fmt::join(readers, ", "))};
    const auto at = first.signal >= 0 ? law.signals.begin() + first.signal : law.signals.end();
    law.signals.insert(at, signal);
}

}  // namespace

int multiplications(const ex& e, const std::set<std::string>& parameters) {
    if (free_of_work(e, parameters) || is_a<symbol>(e) || is_exactly_a<definition>(e)) return 0;
    if (is_a<add>(e)) {
        int n = 0;
        for (size_t i = 0; i < e.nops(); ++i) n += multiplications(e.op(i), parameters);
        return n;
    }
    if (is_a<mul>(e)) {
        const SumTerm t = split(e, parameters);
        int n = is_unit(t.coefficient) ? -1 : 0;
        for (size_t i = 0; i < e.nops(); ++i)
            if (!free_of_work(e.op(i), parameters)) n += 1 + multiplications(e.op(i), parameters);
        return std::max(n, 0);
    }
    if (is_a<power>(e)) {
        const ex& exponent = e.op(1);
        int n = multiplications(e.op(0), parameters);
        if (is_a<numeric>(exponent) && ex_to<numeric>(exponent).is_integer()) n += std::abs(ex_to<numeric>(exponent).to_int()) - 1;
        return n;
    }
    int n = 0;
    for (size_t i = 0; i < e.nops(); ++i) n += multiplications(e.op(i), parameters);
    return n;
}

int multiplications(const Law& law, const std::set<std::string>& parameters) {
    int n = 0;
    for (const Signal& s : law.signals) n += multiplications(s.expr, parameters);
    for (const Mode& mode : law.modes)
        for (const ex& u : mode.outputs) n += multiplications(u, parameters);
    return n;
}

Law factor_sums(const Law& law, const std::set<std::string>& parameters, const std::set<std::string>& reserved) {
    Law out = law;
    Texts texts;
    for (int round = 0; round < kMaxRounds; ++round) {
        const std::optional<Candidate> best = best_candidate(sites_of(out), parameters, texts);
        if (!best) break;
        apply(out, *best, parameters, reserved, texts);
    }
    return out;
}

}  // namespace ctrlgen
