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
// message. A failing case is written to --save DIR (default: the current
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
int run_pipeline(const std::string& text, const fs::path& dir) {
    try {
        const Compiled c = compile_model(parse_spec(text, "fuzz.toml"));
        const auto files = generated_files(c);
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
        static const std::regex form("fuzz\\.toml(:[0-9]+)?: [^\n]+(\n[^\n]*)*");
        if (std::regex_match(std::string(e.what()), form)) return refused;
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
Result run_in_child(const std::string& text, const fs::path& dir) {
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
        std::_Exit(run_pipeline(text, dir));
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
Result check_deeply(const std::string& text, const fs::path& dir) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    const Result r = run_in_child(text, dir);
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
    std::cerr << "usage: ctrlgen_fuzz [--seconds N] [--seed S] [--save DIR] [--check-every K] SEED_SPEC...\n"
                 "       ctrlgen_fuzz --replay CASE...\n";
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    double seconds = 60;
    unsigned seed = 1;
    int check_every = 20;
    bool replay = false;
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
    const auto start = std::chrono::steady_clock::now();
    int cases = 0, accepted_cases = 0;
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < seconds) {
        const std::string text = mutator.mutate(mutator.pick(seeds), seeds);
        ++cases;
        Result r = run_in_child(text, {});
        if (!r.failed && r.accepted && ++accepted_cases % check_every == 0) r = check_deeply(text, scratch);
        if (r.failed) {
            ++failures;
            std::cout << "case " << cases << ": " << r.why << "\n";
            save(save_to, cases, text, r.why);
        }
    }
    fs::remove_all(scratch);
    std::cout << fmt::format("ctrlgen_fuzz: {} cases in {:.0f} s (seed {}), {} accepted, {} failed\n", cases, seconds,
                             seed, accepted_cases, failures);
    return failures ? 1 : 0;
}
