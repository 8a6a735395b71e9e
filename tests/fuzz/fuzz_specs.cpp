// A mutation fuzzer over the spec reader and the whole pipeline (issue 12).
//
//   ctrlgen_fuzz [--seconds N] [--seed S] [--save DIR] [--check-every K] SEED_SPEC...
//   ctrlgen_fuzz --replay CASE...
//
// Each case is a seed spec with a few mutations (an expression, a number, a
// name or a line replaced by a hostile one, bytes flipped, lines spliced from
// another seed). It runs in a child process under a time and a memory limit:
// parse, synthesise every controller, print every file. The outcome must be
// one of two: the spec is accepted, or it is refused with a SpecError whose
// message starts with `fuzz.toml:LINE: ` (or `fuzz.toml: ` for what has no
// line). Everything else is a failure: a crash, a hang, running out of
// memory, an exception that is not a SpecError ("internal error"), a
// malformed message. Every K-th accepted case is also compiled (the headers
// must compile warning-free) and run: every controller's u from the
// generated code must equal GiNaC's at a state, and the command line's
// `analyze --json` and `eval --json` must exit 0 or 1 with JSON or a
// message. A third of the cases are not mutations but the shapes of issue 22
// (ShapeGenerator: integrator chains with transcendental outputs, chains of
// definitions, folded parameters at the ends of double's range, names of 200
// to 300 characters, design constants of 0), judged strictly: a refusal must
// name its line, and an accepted spec's files are written; their sizes are
// options (--chain-states ...; --shapes-only runs only them). A failing case is written to --save DIR (default: the current
// folder) as fuzz-NNNN.toml; put it into tests/fuzz/regressions/ when its
// class is fixed, where the test `fuzz_regressions` replays it for good.
//
// Exit code: 0 when every case passed, 1 when one failed, 2 on bad usage.
#include "output_folder.hpp"
#include "run_ctrlgen.hpp"
#include "pipeline.hpp"
#include "spec/parse.hpp"
#include "synthesis/law.hpp"

#include <fmt/format.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace ctrlgen;

namespace {

// What a child reports through its exit code.
enum Outcome : int {
    accepted = 0,
    refused = 10,           // a SpecError of the right form
    malformed_message = 11, // a SpecError without FILE:LINE
    internal_error = 12,    // any other exception
};

constexpr int kCaseSeconds = 20;
constexpr rlim_t kCaseMemory = rlim_t(4) << 30;

std::string read_file(const fs::path& path) { return test::file_bytes(path.string()); }

// --- Mutations -------------------------------------------------------------

const std::vector<std::string> kHostileNames = {
    "NULL", "INFINITY", "M_PI", "Scalar", "std", "ctrlgen", "main", "abs", "y0", "int", "class", "rate", "drift",
    "Params", "StateVector", "kStates", "out", "p", "c", "x", "u", "memory", "t0", "v_y", "alpha_y_0", "I", "Pi",
    "Euler", "pi", "e", "linux", "errno", "mode", "fault", "model", "derivation", "_x", "__x", "x\xc3\xa9", "1x", ""};

const std::vector<std::string> kHostileNumbers = {
    "0", "-0", "1e-320", "4.9e-324", "1e308", "1.7976931348623157e308", "9007199254740993", "-9007199254740993",
    "123456789012345678901234567890", "nan", "inf", "-inf", "1e-310", "0.0", "-1", "1e300", "2.5", "1_000", "0x10",
    "1e999"};

const std::vector<std::string> kHostileExpressions = {
    "1/u", "u^(-1)", "log(u)", "x1/fe", "{u, x1}", "x1^(10^12)", "(x1+1)^1000000", "x1^x2", "Pi", "Euler", "Catalan",
    "pi", "I", "1/0", "0/0", "sqrt(-1)", "log(0)", "x1/(1+u)", "u^2", "abs(u)", "sign(u)*x1", "", "(", ")", "x1 +",
    "1e999", "x\xe2\x82\x81", "sin(sin(sin(sin(x1))))", "x1*u*u", "exp(1000)", "tan(x1)", "atan2(x1, x2)",
    "1/(x1-x1)", "x1-x1", "0*u", "u-u", "x1^0.5", "(-x1)^(1/3)", "step(x1)", "csgn(x1)"};

std::string nested(const std::string& inner, int depth, const std::string& open, const std::string& close) {
    std::string s;
    for (int i = 0; i < depth; ++i) s += open;
    s += inner;
    for (int i = 0; i < depth; ++i) s += close;
    return s;
}

class Mutator {
public:
    explicit Mutator(unsigned seed) : random_(seed) {}

    size_t below(size_t n) { return n == 0 ? 0 : std::uniform_int_distribution<size_t>(0, n - 1)(random_); }
    template <typename T> const T& pick(const std::vector<T>& v) { return v[below(v.size())]; }

    std::string mutate(std::string spec, const std::vector<std::string>& seeds) {
        const size_t count = 1 + below(3);
        for (size_t i = 0; i < count; ++i) spec = mutate_once(spec, seeds);
        return spec;
    }

private:
    std::string mutate_once(const std::string& spec, const std::vector<std::string>& seeds) {
        switch (below(9)) {
        case 0: return replace_string_value(spec, expression());
        case 1: return replace_match(spec, std::regex("-?[0-9][0-9.eE+-]*"), pick(kHostileNumbers));
        case 2: return replace_name(spec);
        case 3: return replace_string_value(spec, pick(kHostileNames));
        case 4: return delete_line(spec);
        case 5: return duplicate_line(spec);
        case 6: return splice(spec, pick(seeds));
        case 7: return flip_bytes(spec);
        default: return replace_string_value(spec, mutate_expression_text(spec));
        }
    }

    std::string expression() {
        switch (below(4)) {
        case 0: return nested("x1", static_cast<int>(1 + below(400)), "(", ")");
        case 1: return nested("x1", static_cast<int>(1 + below(400)), "sin(", ")");
        case 2: return nested("x1", static_cast<int>(1 + below(400)), "-", "");
        default: return pick(kHostileExpressions);
        }
    }

    // The `"..."` value of a random `key = "..."` line.
    std::string replace_string_value(const std::string& spec, const std::string& value) {
        return replace_match(spec, std::regex("= \"[^\"\n]*\""), "= \"" + value + "\"");
    }

    // An expression of the spec with a token inserted or replaced.
    std::string mutate_expression_text(const std::string& spec) {
        const auto values = matches(spec, std::regex("(rate|expr) *= *\"([^\"\n]*)\""), 2);
        if (values.empty()) return pick(kHostileExpressions);
        std::string e = pick(values);
        const std::vector<std::string> tokens = {"+", "-", "*", "/", "^", "(", ")", "u", "x1", "0", "1e-320", "abs(",
                                                 "sqrt(", "1/", "u*", "^2", "^(-1)", ",", "I"};
        const size_t at = below(e.size() + 1);
        if (below(2) && !e.empty()) e.erase(at == e.size() ? at - 1 : at, 1);
        e.insert(std::min(at, e.size()), pick(tokens));
        return e;
    }

    std::string replace_name(const std::string& spec) {
        const auto names = matches(spec, std::regex("name *= *\"([^\"\n]*)\""), 1);
        if (names.empty()) return spec;
        const std::string from = pick(names), to = pick(kHostileNames);
        if (from.empty()) return spec;
        // Every whole-word use, so that the spec stays consistent.
        return std::regex_replace(spec, std::regex("\\b" + std::regex_replace(from, std::regex("[^A-Za-z0-9_]"), "\\$&") + "\\b"),
                                  to);
    }

    std::vector<std::string> lines(const std::string& spec) {
        std::vector<std::string> out;
        std::istringstream in(spec);
        for (std::string l; std::getline(in, l);) out.push_back(l);
        return out;
    }
    std::string joined(const std::vector<std::string>& ls) {
        std::string s;
        for (const auto& l : ls) s += l + "\n";
        return s;
    }
    std::string delete_line(const std::string& spec) {
        auto ls = lines(spec);
        if (!ls.empty()) ls.erase(ls.begin() + static_cast<long>(below(ls.size())));
        return joined(ls);
    }
    std::string duplicate_line(const std::string& spec) {
        auto ls = lines(spec);
        if (!ls.empty()) {
            const size_t i = below(ls.size());
            ls.insert(ls.begin() + static_cast<long>(below(ls.size())), ls[i]);
        }
        return joined(ls);
    }
    std::string splice(const std::string& spec, const std::string& other) {
        auto ls = lines(spec), os = lines(other);
        if (ls.empty() || os.empty()) return spec;
        const size_t from = below(os.size()), n = 1 + below(6);
        ls.insert(ls.begin() + static_cast<long>(below(ls.size())), os.begin() + static_cast<long>(from),
                  os.begin() + static_cast<long>(std::min(os.size(), from + n)));
        return joined(ls);
    }
    std::string flip_bytes(std::string spec) {
        if (spec.empty()) return spec;
        const size_t n = 1 + below(4);
        for (size_t i = 0; i < n; ++i) spec[below(spec.size())] = static_cast<char>(below(256));
        return spec;
    }

    std::string replace_match(const std::string& spec, const std::regex& pattern, const std::string& with) {
        std::vector<std::pair<size_t, size_t>> spans;
        for (auto it = std::sregex_iterator(spec.begin(), spec.end(), pattern); it != std::sregex_iterator(); ++it)
            spans.emplace_back(static_cast<size_t>(it->position()), static_cast<size_t>(it->length()));
        if (spans.empty()) return spec;
        const auto [at, length] = pick(spans);
        std::string out = spec;
        return out.replace(at, length, with);
    }

    std::vector<std::string> matches(const std::string& spec, const std::regex& pattern, int group) {
        std::vector<std::string> out;
        for (auto it = std::sregex_iterator(spec.begin(), spec.end(), pattern); it != std::sregex_iterator(); ++it)
            out.push_back((*it)[group]);
        return out;
    }

    std::mt19937 random_;
};

// --- The shapes of issue 22 ----------------------------------------------------
//
// Hand-written hostile cases that mutations rarely reach: long chains of
// integrators with transcendental outputs, deep chains of definitions each
// used several times, folded parameters at the ends of double's range, names
// too long for a file, design constants of 0. Their sizes are parameters
// (command-line options): the chains stay where the generator is fast today
// (issue 22.1 and 22.2: each Lie derivative or definition level doubles the
// work); raise them as the blow-ups are fixed.
struct ShapeSizes {
    int chain_states = 10;         // --chain-states: sin(x1), cos(x1)*exp(x1), ... on this many integrators
    int nested_chain_states = 6;   // --nested-chain-states: composed outputs (atan, tanh, exp(exp(...)) up to 4 deep) on at most this many
    int definition_depth = 10;     // --definition-depth: d_k written with d_(k-1) twice or more
    int transcendental_depth = 6;  // --transcendental-depth: the same with exp(d)*d - d levels
    int name_min = 200, name_max = 300;  // --name-length MIN-MAX: model, controller, state and parameter names
};

// Values at and beyond the ends of double's range, and their products' neighbours.
const std::vector<std::string> kExtremeValues = {
    "1e-320", "4.9e-324", "1e-310", "2.2250738585072014e-308", "1e-308", "1e-160", "1e-154", "1e154", "1e160",
    "1e300",  "1e308",    "1.7976931348623157e308", "400", "-400", "1e-300", "0.5", "-1e308", "-1e-320"};

// Expressions of x1, x2 and a parameter m (and n): where a folded value meets the printer.
const std::vector<std::string> kFoldedUses = {
    "x1/m", "m*x1", "m*m*x1", "m*10*x1", "x1/(m*m)", "10^m*x1", "x2^m", "sin(m*x1)*m", "exp(m)*x1", "m*n*x1", "x1/(m*n)",
    "m*x1 + n*x2", "(m + n)*x1", "x1*m^2/n", "1e10*m*x1", "m*1e-10*x1"};

// Outputs of an integrator chain: products of one level (each Lie
// derivative about 4 times the last on 10 states today) and compositions
// (atan(x1) on 8 states 2.6 s, on 10 past 20 s).
const std::vector<std::string> kChainOutputs = {"sin(x1)", "cos(x1)*exp(x1) - 1", "sin(x1)*exp(x1)", "exp(x1) - 1",
                                                "sin(x1) + x1", "x1*exp(x1)"};
const std::vector<std::string> kComposedOutputs = {"atan(x1)", "tanh(x1)", "sin(cos(x1) - 1)", "exp(exp(x1)) - exp(1)",
                                                   "exp(exp(exp(x1))) - exp(exp(1))", "exp(exp(exp(exp(x1)))) - exp(exp(exp(1)))"};

// Each definition written with the one before, D, twice or more.
const std::vector<std::string> kPolynomialLevels = {"(D + 1)*(D - 2)", "D*D - D", "sin(D) + D^2", "(D + x2)*(D - 1)",
                                                    "D^2/2 + D"};
const std::vector<std::string> kTranscendentalLevels = {"exp(D)*D - D", "sin(D)*cos(D) + D", "exp(D - 1)*D"};

class ShapeGenerator {
public:
    ShapeGenerator(Mutator& random, ShapeSizes sizes) : random_(random), sizes_(sizes) {}

    std::string generate(const std::vector<std::string>& seeds) {
        switch (random_.below(6)) {
        case 0: return integrator_chain();
        case 1: return definition_chain();
        case 2: return folded_extreme();
        case 3: return folded_extreme_in(random_.pick(seeds));
        case 4: return long_names(random_.pick(seeds));
        default: return zero_design_constant(random_.pick(seeds));
        }
    }

private:
    int between(int low, int high) { return low + static_cast<int>(random_.below(static_cast<size_t>(std::max(1, high - low + 1)))); }

    static std::string controller(int relative_degree) {
        std::string poles;
        for (int k = 1; k <= relative_degree; ++k) poles += (k > 1 ? ", " : "") + std::to_string(-k);
        return "[[controller]]\nname = \"fl\"\nmethod = \"io_linearization\"\npoles = [[" + poles + "]]\n";
    }

    // x1' = x2, ..., xn' = u with a transcendental output: relative degree n.
    std::string integrator_chain() {
        const bool composed = random_.below(3) == 0;
        const std::string output = random_.pick(composed ? kComposedOutputs : kChainOutputs);
        const int n = between(2, composed ? sizes_.nested_chain_states : sizes_.chain_states);
        std::string spec = "name = \"chain\"\n";
        for (int i = 1; i <= n; ++i)
            spec += fmt::format("[[state]]\nname = \"x{}\"\nrate = \"{}\"\n", i, i < n ? fmt::format("x{}", i + 1) : "u");
        spec += "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"" + output + "\"\n";
        return random_.below(4) ? spec + controller(n) : spec;
    }

    // d0 = x1, d_k = LEVEL(d_(k-1)); the last ones used in a rate, an output and another rate.
    std::string definition_chain() {
        const bool transcendental = random_.below(3) == 0;
        const int depth = between(1, transcendental ? sizes_.transcendental_depth : sizes_.definition_depth);
        const std::string& level = random_.pick(transcendental ? kTranscendentalLevels : kPolynomialLevels);
        std::string spec = "name = \"definitions\"\n[definitions]\nd0 = \"x1\"\n";
        for (int k = 1; k <= depth; ++k)
            spec += fmt::format("d{} = \"{}\"\n", k, std::regex_replace(level, std::regex("D"), fmt::format("d{}", k - 1)));
        const int half = depth / 2;
        spec += fmt::format("[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"d{} + d{}*x2 + u\"\n",
                            depth, half);
        spec += fmt::format("[[state]]\nname = \"x3\"\nrate = \"-x3 + d{}\"\n", half);
        spec += "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"" +
                std::string(random_.below(2) ? "x1" : fmt::format("x1 + d{}*x3", half)) + "\"\n";
        return random_.below(4) ? spec + controller(2) : spec;
    }

    std::string parameter_line(const std::string& name) {
        return name + " = { value = " + random_.pick(kExtremeValues) + ", fold = " + (random_.below(4) ? "true" : "false") + " }\n";
    }

    // A small plant where folded values at the ends of double's range meet the printer.
    std::string folded_extreme() {
        std::string spec = "name = \"folded\"\n[parameters]\n" + parameter_line("m") + parameter_line("n");
        spec += "[[state]]\nname = \"x1\"\nrate = \"x2\"\n[[state]]\nname = \"x2\"\nrate = \"" + random_.pick(kFoldedUses) +
                (random_.below(2) ? " + u" : " + " + random_.pick(kFoldedUses) + "*u") + "\"\n";
        spec += "[[input]]\nname = \"u\"\n[[output]]\nname = \"y\"\nexpr = \"x1\"\n";
        return random_.below(3) ? spec + controller(2) : spec;
    }

    // A parameter of a seed at an extreme value, folded.
    std::string folded_extreme_in(const std::string& seed) {
        return replace_one(seed, std::regex("= \\{ *value *= *[-0-9.eE+]+"), "= { value = " + random_.pick(kExtremeValues) + ", fold = true");
    }

    std::string long_name() {
        const int length = between(sizes_.name_min, sizes_.name_max);
        std::string name = "n";
        static const std::string alphabet = "abcdefghijklmnopqrstuvwxyz0123456789";
        while (static_cast<int>(name.size()) < length) name += alphabet[random_.below(alphabet.size())];
        return name;
    }

    // One name of a seed (the model's, a controller's, a state's or a
    // parameter's) 200 to 300 characters long; a quantity in every use.
    std::string long_names(const std::string& seed) {
        switch (random_.below(4)) {
        case 0: {
            // The model's: the first `name` line (top-level keys come before the tables).
            std::smatch m;
            if (!std::regex_search(seed, m, std::regex("(^|\n)name *= *\"[^\"\n]*\""))) return seed;
            return seed.substr(0, static_cast<size_t>(m.position())) + std::string(m[1]) + "name = \"" + long_name() + "\"" +
                   seed.substr(static_cast<size_t>(m.position() + m.length()));
        }
        case 1: {
            const std::regex controller_name("(\\[\\[controller\\]\\]\nname *= *)\"[^\"\n]*\"");
            std::smatch m;
            if (!std::regex_search(seed, m, controller_name)) return seed;
            return replace_one(seed, controller_name, std::string(m[1]) + "\"" + long_name() + "\"");
        }
        default: {
            const std::regex declared(random_.below(2) ? "\\[\\[state\\]\\]\nname *= *\"([A-Za-z_][A-Za-z0-9_]*)\""
                                                      : "\n([A-Za-z_][A-Za-z0-9_]*) *= *\\{ *value");
            std::vector<std::string> names;
            for (auto it = std::sregex_iterator(seed.begin(), seed.end(), declared); it != std::sregex_iterator(); ++it)
                names.push_back((*it)[1]);
            if (names.empty()) return seed;
            return std::regex_replace(seed, std::regex("\\b" + random_.pick(names) + "\\b"), long_name());
        }
        }
    }

    // A number of a [[controller]] at 0 or an extreme, or a design point
    // with a parameter at 0 for the voltage-bearing method.
    std::string zero_design_constant(const std::string& seed) {
        const size_t start = seed.find("[[controller]]");
        if (start == std::string::npos) return seed;
        const std::string value = random_.below(3) ? "0" : random_.pick(kExtremeValues);
        if (seed.find("output_feedback_backstepping") != std::string::npos && random_.below(2)) {
            std::vector<std::string> parameters;
            const std::regex declared("\n([A-Za-z_][A-Za-z0-9_]*) *= *\\{ *value");
            for (auto it = std::sregex_iterator(seed.begin(), seed.end(), declared); it != std::sregex_iterator(); ++it)
                parameters.push_back((*it)[1]);
            if (!parameters.empty()) {
                const std::string design = "design = { " + random_.pick(parameters) + " = " + value + " }";
                const std::string without = std::regex_replace(seed, std::regex("\ndesign *= *\\{[^}\n]*\\}"), "");
                return std::regex_replace(without, std::regex("(method *= *\"output_feedback_backstepping\"\n)"), "$1" + design + "\n",
                                          std::regex_constants::format_first_only);
            }
        }
        // A number that stands alone (not the 1 of x1), after the first [[controller]].
        std::vector<std::pair<size_t, size_t>> numbers;
        const std::regex number("-?[0-9][0-9.eE+-]*");
        for (auto it = std::sregex_iterator(seed.begin() + static_cast<long>(start), seed.end(), number); it != std::sregex_iterator(); ++it) {
            const size_t at = start + static_cast<size_t>(it->position());
            const char before = seed[at - 1];
            if (!std::isalnum(static_cast<unsigned char>(before)) && before != '_' && before != '.')
                numbers.emplace_back(at, static_cast<size_t>(it->length()));
        }
        if (numbers.empty()) return seed;
        const auto [at, length] = numbers[random_.below(numbers.size())];
        std::string out = seed;
        return out.replace(at, length, value);
    }

    // One match of `pattern` (a random one) replaced by `with`.
    std::string replace_one(const std::string& text, const std::regex& pattern, const std::string& with) {
        std::vector<std::pair<size_t, size_t>> spans;
        for (auto it = std::sregex_iterator(text.begin(), text.end(), pattern); it != std::sregex_iterator(); ++it)
            spans.emplace_back(static_cast<size_t>(it->position()), static_cast<size_t>(it->length()));
        if (spans.empty()) return text;
        const auto [at, length] = spans[random_.below(spans.size())];
        std::string out = text;
        return out.replace(at, length, with);
    }

    Mutator& random_;
    ShapeSizes sizes_;
};

// --- One case ----------------------------------------------------------------

// A state where the laws are evaluated: small, distinct, nonzero values (a
// state of zeros is where many laws are singular).
std::vector<double> probe_state(size_t n) {
    std::vector<double> x(n);
    for (size_t i = 0; i < n; ++i) x[i] = 1e-3 * (1.0 + 0.37 * static_cast<double>(i)) * (i % 2 ? -1 : 1);
    return x;
}

// In the child: the pipeline on `text`; with `dir`, the files and a driver
// that prints every law's u at the probe state, and GiNaC's values beside it.
// `strict` (the shapes of issue 22): a refusal must name a line, and an
// accepted spec's files are written (a name too long for a file must be
// refused by the reader, not fail here).
int run_pipeline(const std::string& text, const fs::path& dir, bool strict) {
    try {
        const Compiled c = compile_model(parse_spec(text, "fuzz.toml"));
        const auto files = generated_files(c);
        if (dir.empty() && strict) {
            const fs::path written = fs::temp_directory_path() / fmt::format("ctrlgen-fuzz-write-{}", ::getpid());
            write_model_files({ModelFiles{c.model.name, files}}, written.string());
            fs::remove_all(written);
        }
        if (dir.empty()) return accepted;
        write_model_files({ModelFiles{c.model.name, files}}, dir.string());
        const std::vector<double> x = probe_state(c.model.states.size());
        std::string driver = "#include <cstdio>\n";
        for (const Law& law : c.laws) driver += "#include \"" + c.model.name + "/" + law.name + ".hpp\"\n";
        driver += "int main() {\n";
        std::ofstream expected(dir / "expected.txt");
        expected.precision(17);
        for (const Law& law : c.laws) {
            GiNaC::lst point = c.model.parameter_values();
            for (size_t i = 0; i < x.size(); ++i) point.append(c.model.states[i].symbol == x[i]);
            for (const Variable& d : c.model.disturbances) point.append(d.symbol == 0);
            for (const LawParameter& p : law.parameters) point.append(p.symbol == p.value);
            if (law.remembers_mode) point.append(law.previous_mode == static_cast<int>(law.initial_mode));
            try {
                const LawValue v = evaluate(law, point);
                for (size_t j = 0; j < v.outputs.size(); ++j)
                    if (std::isfinite(v.outputs[j])) expected << law.name << " " << j << " " << v.outputs[j] << "\n";
            } catch (const std::exception&) {
                continue;  // singular at the probe state: nothing to compare
            }
            const std::string m = c.model.name, l = m + "::" + law.name;
            driver += "  {\n    const " + m + "::Params<double> p{};\n    const " + l + "::Gains<double> c{};\n";
            driver += "    " + m + "::StateVector<double> x{};\n";
            for (size_t i = 0; i < x.size(); ++i) driver += fmt::format("    x[{}] = {:.17g};\n", i, x[i]);
            driver += "    " + l + "::ControllerMemory<double> memory{};\n";
            driver += "    const auto out = " + l + "::evaluate(p, c, " + l + "::measure(p, x), memory);\n";
            driver += "    for (int j = 0; j < out.u.size(); ++j) std::printf(\"" + law.name +
                      " %d %.17g %d\\n\", j, static_cast<double>(out.u[j]), out.mode == " + l +
                      "::Mode::fault ? 1 : 0);\n  }\n";
        }
        driver += "}\n";
        std::ofstream(dir / "driver.cpp") << driver;
        return accepted;
    } catch (const SpecError& e) {
        static const std::regex form("fuzz\\.toml(:[0-9]+)?: [^\n]+(\n[^\n]*)*"), with_line("fuzz\\.toml:[0-9]+: [^\n]+(\n[^\n]*)*");
        if (std::regex_match(std::string(e.what()), strict ? with_line : form)) return refused;
        std::cerr << "malformed message: " << e.what() << "\n";
        return malformed_message;
    } catch (const std::exception& e) {
        std::cerr << "internal error: " << e.what() << "\n";
        return internal_error;
    }
}

struct Result {
    bool failed = false;
    bool accepted = false;
    std::string why;
};

// The child's fate, as the parent sees it.
Result run_in_child(const std::string& text, const fs::path& dir, bool strict = false) {
    std::fflush(nullptr);
    int pipe_ends[2];
    if (::pipe(pipe_ends) != 0) return {true, false, "pipe() failed"};
    const pid_t child = ::fork();
    if (child == 0) {
        ::close(pipe_ends[0]);
        ::dup2(pipe_ends[1], 2);  // what the child says goes into the report
        const rlimit memory{kCaseMemory, kCaseMemory};
        ::setrlimit(RLIMIT_AS, &memory);
        ::alarm(kCaseSeconds);
        std::_Exit(run_pipeline(text, dir, strict));
    }
    ::close(pipe_ends[1]);
    std::string said;
    char buffer[4096];
    for (ssize_t n; (n = ::read(pipe_ends[0], buffer, sizeof buffer)) > 0;)
        if (said.size() < 2000) said.append(buffer, static_cast<size_t>(n));
    ::close(pipe_ends[0]);
    int status = 0;
    ::waitpid(child, &status, 0);
    if (WIFSIGNALED(status)) {
        const int signal = WTERMSIG(status);
        return {true, false,
                signal == SIGALRM ? fmt::format("hang: more than {} s", kCaseSeconds)
                                  : fmt::format("crash: signal {} ({})", signal, ::strsignal(signal))};
    }
    switch (WEXITSTATUS(status)) {
    case accepted: return {false, true, ""};
    case refused: return {false, false, ""};
    case malformed_message: return {true, false, "a spec error without FILE:LINE: " + said};
    case internal_error: return {true, false, said};
    default: return {true, false, fmt::format("exit code {}: {}", WEXITSTATUS(status), said)};
    }
}

int shell(const std::string& command) {
    const int status = std::system(command.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

// The accepted case, compiled and run; the command line on it.
Result check_deeply(const std::string& text, const fs::path& dir, bool strict = false) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    const Result r = run_in_child(text, dir, strict);
    if (r.failed || !r.accepted) return r;
    const std::string compile = std::string(CTRLGEN_CXX) +
                                " -std=c++17 -O0 -Wall -Wextra -Wpedantic -Wconversion -Werror -I" +
                                test::shell_quoted(dir.string()) + " -I" + test::shell_quoted(std::string(CTRLGEN_SOURCE_DIR) + "/runtime") +
                                " " + test::shell_quoted((dir / "driver.cpp").string()) + " -o " +
                                test::shell_quoted((dir / "driver").string()) + " > " + test::shell_quoted((dir / "compile.log").string()) +
                                " 2>&1";
    if (shell(compile) != 0) return {true, true, "accepted, but the generated code does not compile: " + read_file(dir / "compile.log").substr(0, 600)};
    if (shell("timeout 20 " + test::shell_quoted((dir / "driver").string()) + " > " + test::shell_quoted((dir / "got.txt").string())) != 0)
        return {true, true, "the generated code does not run"};
    std::map<std::string, double> got;
    std::map<std::string, bool> faulted;
    {
        std::istringstream in(read_file(dir / "got.txt"));
        std::string law;
        int j, fault;
        double v;
        while (in >> law >> j >> v >> fault) {
            got[law + " " + std::to_string(j)] = v;
            faulted[law + " " + std::to_string(j)] = fault != 0;
        }
    }
    std::istringstream expected(read_file(dir / "expected.txt"));
    std::string law;
    int j;
    double v;
    while (expected >> law >> j >> v) {
        const std::string key = law + " " + std::to_string(j);
        if (!got.count(key)) return {true, true, "no generated value for " + key};
        const double g = got[key];
        // A fault where GiNaC's value is near double's end: the generated
        // code's order of operations overflowed, and said so (Mode::fault).
        if (faulted[key] && std::abs(v) > 1e300) continue;
        if (!(std::abs(g - v) <= 1e-8 * std::max({std::abs(g), std::abs(v), 1e-12})))
            return {true, true, fmt::format("{}: generated u = {:.17g}, GiNaC {:.17g}", key, g, v)};
    }
    // The command line: analyze and eval exit 0 (JSON) or 1 (a spec error).
    const fs::path spec = dir / "fuzz.toml";
    std::ofstream(spec, std::ios::binary) << text;
    for (const std::string& verb : {std::string("analyze ") + test::shell_quoted(spec.string()) + " --json",
                                    std::string("eval ") + test::shell_quoted(spec.string()) + " --json --at x1=0.001"}) {
        const int code = shell("timeout 60 " + std::string(CTRLGEN_EXE) + " " + verb + " > /dev/null 2> " +
                               test::shell_quoted((dir / "cli.err").string()));
        const std::string err = read_file(dir / "cli.err");
        if (code > 2 || err.find("internal error") != std::string::npos)
            return {true, true, fmt::format("`ctrlgen {}` exit {}: {}", verb.substr(0, verb.find(' ')), code, err.substr(0, 300))};
    }
    return {false, true, ""};
}

void save(const fs::path& folder, int index, const std::string& text, const std::string& why) {
    fs::create_directories(folder);
    const fs::path path = folder / fmt::format("fuzz-{:04}.toml", index);
    std::string comment = "# " + std::regex_replace(why, std::regex("\n"), "\n# ") + "\n";
    std::ofstream(path, std::ios::binary) << comment << text;
    std::cout << "  saved " << path.string() << "\n";
}

int usage() {
    std::cerr << "usage: ctrlgen_fuzz [--seconds N] [--seed S] [--save DIR] [--check-every K] [--shapes-only]\n"
                 "                    [--chain-states N] [--nested-chain-states N] [--definition-depth N]\n"
                 "                    [--transcendental-depth N] [--name-length MIN-MAX] SEED_SPEC...\n"
                 "       ctrlgen_fuzz --replay CASE...\n";
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    double seconds = 60;
    unsigned seed = 1;
    int check_every = 20;
    bool replay = false, shapes_only = false;
    ShapeSizes sizes;
    fs::path save_to = ".";
    std::vector<std::string> files;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        auto value = [&]() -> std::string {
            if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
            return argv[++i];
        };
        try {
            if (a == "--seconds") seconds = std::stod(value());
            else if (a == "--seed") seed = static_cast<unsigned>(std::stoul(value()));
            else if (a == "--check-every") check_every = std::max(1, std::stoi(value()));
            else if (a == "--save") save_to = value();
            else if (a == "--replay") replay = true;
            else if (a == "--shapes-only") shapes_only = true;
            else if (a == "--chain-states") sizes.chain_states = std::max(2, std::stoi(value()));
            else if (a == "--nested-chain-states") sizes.nested_chain_states = std::max(2, std::stoi(value()));
            else if (a == "--definition-depth") sizes.definition_depth = std::max(1, std::stoi(value()));
            else if (a == "--transcendental-depth") sizes.transcendental_depth = std::max(1, std::stoi(value()));
            else if (a == "--name-length") {
                const std::string range = value();
                const size_t dash = range.find('-');
                if (dash == std::string::npos) return usage();
                sizes.name_min = std::max(1, std::stoi(range.substr(0, dash)));
                sizes.name_max = std::max(sizes.name_min, std::stoi(range.substr(dash + 1)));
            }
            else if (!a.empty() && a[0] == '-') return usage();
            else files.push_back(a);
        } catch (const std::exception&) {
            return usage();
        }
    }
    if (files.empty()) return usage();
    const fs::path scratch = fs::temp_directory_path() / fmt::format("ctrlgen-fuzz-{}", ::getpid());

    int failures = 0;
    if (replay) {
        for (const std::string& f : files) {
            const Result r = check_deeply(read_file(f), scratch);
            std::cout << (r.failed ? "FAIL " : "ok   ") << f << (r.failed ? "" : r.accepted ? " (accepted)" : " (refused)")
                      << (r.failed ? ": " + r.why : "") << "\n";
            failures += r.failed;
        }
        fs::remove_all(scratch);
        return failures ? 1 : 0;
    }

    std::vector<std::string> seeds;
    for (const std::string& f : files) seeds.push_back(read_file(f));
    Mutator mutator(seed);
    ShapeGenerator shapes(mutator, sizes);
    const auto start = std::chrono::steady_clock::now();
    int cases = 0, accepted_cases = 0, shape_cases = 0;
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < seconds) {
        // A third of the cases (all with --shapes-only) are issue 22's shapes, judged strictly.
        const bool shape = shapes_only || mutator.below(3) == 0;
        const std::string text = shape ? shapes.generate(seeds) : mutator.mutate(mutator.pick(seeds), seeds);
        ++cases;
        shape_cases += shape;
        Result r = run_in_child(text, {}, shape);
        if (!r.failed && r.accepted && ++accepted_cases % check_every == 0) r = check_deeply(text, scratch, shape);
        if (r.failed) {
            ++failures;
            std::cout << "case " << cases << ": " << r.why << "\n";
            save(save_to, cases, text, r.why);
        }
    }
    fs::remove_all(scratch);
    std::cout << fmt::format("ctrlgen_fuzz: {} cases ({} of issue 22's shapes) in {:.0f} s (seed {}), {} accepted, {} failed\n",
                             cases, shape_cases, seconds, seed, accepted_cases, failures);
    return failures ? 1 : 0;
}
