// ctrlgen: generate, analyze, eval. Exit 0 on success, 1 on bad input (the
// spec), 2 on bad usage (the command line). This file is the command line:
// help, argument parsing, dispatch and generate; what analyze and eval show
// is built as one view each (cli/analysis_view.hpp, cli/eval.hpp) and
// printed as JSON or as text from that view.
#include "cli/analysis_view.hpp"
#include "cli/eval.hpp"
#include "cli/observability_view.hpp"
#include "cli/point.hpp"
#include "cli/usage.hpp"
#include "generated_c.hpp"
#include "output_folder.hpp"
#include "pipeline.hpp"
#include "spec/spec_file.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

using namespace ctrlgen;
using ctrlgen::cli::UsageError;

namespace {

const char* const kUsage =
    "usage: ctrlgen generate SPEC... [-o DIR] [--language cpp|c99] [--python]\n"
    "       ctrlgen analyze  SPEC [--at k=v,...] [--json] [--flatness] [--measure y1,...]\n"
    "       ctrlgen eval     SPEC --at k=v,... [--set p=v,...] [--json] [--flatness] [--measure y1,...]\n"
    "       ctrlgen VERB --help\n"
    "       ctrlgen --version\n";

const char* const kGenerateHelp =
    "usage: ctrlgen generate SPEC... [-o DIR] [--language cpp|c99] [--python]\n\n"
    "Emits, for every SPEC, DIR/NAME/model.hpp (the plant), DIR/NAME/CONTROLLER.hpp (one per\n"
    "[[controller]]) and DIR/NAME/derivation.md (the derivation, in LaTeX). DIR defaults to\n"
    "generated/. With --language c99, C99 instead of C++ (the default, cpp): model.h and\n"
    "model.c, CONTROLLER.h and CONTROLLER.c (docs/c99-backend.md). With --python, the C++\n"
    "headers and DIR/NAME/python_module.cpp, a pybind11 module binding them for Python\n"
    "(docs/python.md; python3 -m ctrlgen build SPEC builds and imports it).\n"
    "The same spec always gives the same bytes. All files or none: when a spec\n"
    "or a write fails, DIR stays as it was. Files an earlier run wrote in DIR/NAME/ that\n"
    "this one does not (a removed controller's header) are removed; other files stay. Two\n"
    "specs with one model name are an error. See docs/cli.md.\n";

const char* const kAnalyzeHelp =
    "usage: ctrlgen analyze SPEC [--at k=v,...] [--json] [--flatness] [--measure y1,...]\n\n"
    "Prints the derivation for all outputs of SPEC: the definitions (and the intermediates\n"
    "of mass-matrix blocks) every expression below is written with, f and g, Lie\n"
    "derivatives, relative degrees, decoupling matrix and its determinant, singular set,\n"
    "the i/o-linearizing law, the normal form and the zero dynamics with a stability\n"
    "verdict at their equilibrium (the outputs at their set point; [operating_point] is a\n"
    "hint), and the flatness analysis: the sequence H_k, the Brunovsky chains, the flat\n"
    "outputs and their singular sets. The flatness analysis runs when a flat_linearization\n"
    "controller uses it or --flatness asks for it (it can cost more than the rest).\n"
    "Where the decoupling matrix is singular everywhere, or a controller asks for it\n"
    "(dynamic_extension = true), the dynamic extension: its steps, the extension states,\n"
    "the extended relative degrees and singular set.\n"
    "Last, every controller: generated (its verdict, warnings, design-time parameters)\n"
    "or refused, with the reason generate would exit 1 with; analyze itself exits 0.\n"
    "--at adds the linearisation at that point, as eval gives it (states, inputs and\n"
    "disturbances not given are 0; parameters keep their spec values): A, B, C, the\n"
    "eigenvalues of A and the controllability and observability ranks. Without --at there\n"
    "is none: the origin need not be an equilibrium, nor off the singular set.\n"
    "Observability, for each [[observer]] (its measurements) and for --measure's outputs:\n"
    "the codistribution's rows (Lie derivatives along f + g u, the inputs as symbols held\n"
    "constant, chosen by the observability indices), its generic rank, where it drops, and\n"
    "the observability normal form with how the inputs enter it.\n"
    "--json prints the same as one object (see docs/cli.md).\n";

const char* const kEvalHelp =
    "usage: ctrlgen eval SPEC --at k=v,... [--set p=v,...] [--json] [--flatness] [--measure y1,...]\n\n"
    "Evaluates the derivation and every controller at a point. --at gives states, inputs\n"
    "and disturbances (those not given are 0); --set overrides parameters (those not\n"
    "given keep their spec values). Unknown names, a name given twice and --at or --set\n"
    "given twice are errors. Prints, as text or with --json as one object: model,\n"
    "definitions (name: value), f, g, outputs (name, relative_degree or null with a\n"
    "diagnostic, lie_f, lg_lf), decoupling_matrix, decoupling (defined, singular_everywhere\n"
    "and a diagnostic when either fails), linearization (at: the point, A, B, C there,\n"
    "eigenvalues of A, controllability_rank, observability_rank), flat_outputs (functions,\n"
    "relative_degrees, decoupling_matrix; when the flatness analysis ran, see analyze\n"
    "--help), controllers (u, mode and the law's signals; a law that switches with\n"
    "hysteresis is evaluated as on its first call; a refused one: refused, its reason),\n"
    "observability (per [[observer]] and for --measure's outputs: the codistribution's rank\n"
    "at the point and its singular values with each state scaled by half its range).\n";

// How a child that compiled a spec ended, when it neither succeeded nor said
// why it failed: killed by a signal (a stack overflow is SIGSEGV, the kernel's
// out-of-memory killer sends SIGKILL), or an exit code the child does not use.
std::string how_the_child_ended(int status) {
    if (WIFSIGNALED(status)) {
        const int signal = WTERMSIG(status);
        const char* abbreviation = sigabbrev_np(signal);
        return fmt::format("was killed by signal {} ({})", signal,
                           abbreviation ? std::string("SIG") + abbreviation : std::string(strsignal(signal)));
    }
    return fmt::format("exited with code {}", WEXITSTATUS(status));
}

// The files of one spec in one language, its laws' warnings on stderr.
std::vector<std::pair<std::string, std::string>> files_of(const std::string& spec, Language language) {
    const Compiled compiled = compile_spec(spec);
    for (const Law& law : compiled.laws)
        for (const std::string& warning : law.warnings) std::cerr << spec << ": warning: " << warning << "\n";
    if (language == Language::c99) return generated_c_files(compiled);
    return language == Language::python ? generated_python_files(compiled) : generated_files(compiled);
}

// The files of one spec, compiled in a child process, for crash isolation
// only: a spec that kills the compiler (a stack overflow is SIGSEGV, the
// out-of-memory killer sends SIGKILL) is reported as an internal error that
// names the spec, and nothing is written, where one process would die with
// no word on which spec did it (CliGenerate.AChildKilledByASignalIsReported).
// Not for determinism: a spec's bytes do not depend on what the process
// compiled before it (Determinism.AllSpecsInOneProcessInFourOrders compiles
// all of specs/ in one process in four orders). The child reports a bad spec
// on stderr itself (exit code 1); a child that dies without a word is
// reported here. Either way this returns nothing.
std::optional<std::vector<std::pair<std::string, std::string>>> files_in_own_process(const std::string& spec,
                                                                                   Language language) {
    std::cout.flush();
    int channel[2];
    if (pipe(channel) != 0) return files_of(spec, language);
    const pid_t child = fork();
    if (child < 0) {
        close(channel[0]), close(channel[1]);
        return files_of(spec, language);
    }
    if (child == 0) {
        close(channel[0]);
        int code = 0;
        std::string bytes;
        try {
            for (const auto& [path, text] : files_of(spec, language))
                bytes += std::to_string(path.size()) + " " + std::to_string(text.size()) + "\n" + path + text;
        } catch (const SpecError& e) {
            std::cerr << e.what() << "\n";
            code = 1;
        } catch (const std::exception& e) {
            std::cerr << "ctrlgen: internal error: " << e.what() << "\n";
            code = 1;
        }
        for (size_t at = 0; at < bytes.size();) {
            const ssize_t n = write(channel[1], bytes.data() + at, bytes.size() - at);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) {
                std::cerr << "ctrlgen: internal error: " << spec << ": cannot pass the generated files to the parent process: "
                          << std::strerror(errno) << "\n";
                _exit(1);
            }
            at += static_cast<size_t>(n);
        }
        close(channel[1]);
        _exit(code);
    }
    close(channel[1]);
    std::string bytes;
    char buffer[65536];
    for (ssize_t n; (n = read(channel[0], buffer, sizeof buffer)) > 0;) bytes.append(buffer, static_cast<size_t>(n));
    close(channel[0]);
    int status = 0;
    while (waitpid(child, &status, 0) < 0 && errno == EINTR) {
    }
    if (WIFEXITED(status) && WEXITSTATUS(status) == 1) return std::nullopt;  // the child said why
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        std::cerr << "ctrlgen: internal error: " << spec << ": the process that compiled it " << how_the_child_ended(status)
                  << "\n";
        return std::nullopt;
    }
    std::vector<std::pair<std::string, std::string>> files;
    for (size_t at = 0; at < bytes.size();) {
        const size_t line = bytes.find('\n', at);
        const size_t space = bytes.find(' ', at);
        const size_t path_size = std::stoul(bytes.substr(at, space - at)), text_size = std::stoul(bytes.substr(space + 1, line - space - 1));
        files.push_back({bytes.substr(line + 1, path_size), bytes.substr(line + 1 + path_size, text_size)});
        at = line + 1 + path_size + text_size;
    }
    return files;
}

struct GenerateArguments {
    std::string out = "generated";
    std::vector<std::string> specs;
    Language language = Language::cpp;
};

// --language's value: cpp (the default) or c99.
Language language_of(const std::string& value) {
    if (value == "cpp") return Language::cpp;
    if (value == "c99") return Language::c99;
    throw UsageError("generate: --language `" + value + "`: cpp or c99");
}

GenerateArguments generate_arguments(const std::vector<std::string>& args) {
    GenerateArguments parsed;
    bool out_given = false, language_given = false, python = false;
    for (size_t i = 0; i < args.size(); ++i) {
        if (args[i] == "-o") {
            if (i + 1 >= args.size()) throw UsageError("generate: -o needs a directory");
            // Taking the last of two would write somewhere the reader of the command line does not expect.
            if (out_given)
                throw UsageError("generate: -o is given twice (`" + parsed.out + "` and `" + args[i + 1] +
                                 "`): one invocation writes into one directory");
            parsed.out = args[++i];
            out_given = true;
        } else if (args[i] == "--language") {
            if (i + 1 >= args.size()) throw UsageError("generate: --language needs a value (cpp or c99)");
            if (language_given) throw UsageError("generate: --language is given twice");
            parsed.language = language_of(args[++i]);
            language_given = true;
        } else if (args[i] == "--python") {
            if (python) throw UsageError("generate: --python is given twice");
            python = true;
        } else if (!args[i].empty() && args[i][0] == '-') {
            throw UsageError("generate: unknown option `" + args[i] + "`");
        } else {
            parsed.specs.push_back(args[i]);
        }
    }
    if (parsed.specs.empty()) throw UsageError("generate: no SPEC given");
    if (python && parsed.language == Language::c99)
        throw UsageError("generate: --python binds the C++ headers: it does not go with --language c99");
    if (python) parsed.language = Language::python;
    std::error_code ec;
    if (std::filesystem::exists(parsed.out, ec) && !std::filesystem::is_directory(parsed.out, ec))
        throw UsageError("generate: -o `" + parsed.out + "` is a file, not a directory");
    return parsed;
}

// The specs without the repetitions of one file (`generate a.toml a.toml`, or
// the same file by two paths): compiled once, written once.
std::vector<std::string> distinct_files(const std::vector<std::string>& specs) {
    std::vector<std::string> distinct;
    for (const std::string& spec : specs) {
        bool repeated = false;
        for (const std::string& earlier : distinct) {
            std::error_code ec;
            repeated = repeated || earlier == spec || std::filesystem::equivalent(earlier, spec, ec);
        }
        if (!repeated) distinct.push_back(spec);
    }
    return distinct;
}

// Two specs of one model name would write one folder DIR/NAME/, the second
// overwriting part of the first: a SpecError at the second spec's `name`.
void check_distinct_models(const std::vector<std::string>& specs, const std::vector<ModelFiles>& models,
                           const std::string& out) {
    for (size_t i = 0; i < models.size(); ++i)
        for (size_t k = 0; k < i; ++k)
            if (models[i].name == models[k].name)
                throw SpecError(model_name_location(specs[i]),
                                "key `name`: the model `" + models[i].name + "` is also the model of " +
                                    model_name_location(specs[k]).str() + ": both would be written to " +
                                    (std::filesystem::path(out) / models[i].name).string() +
                                    "/ (rename one, or generate them into different -o directories)");
}

// Compiles every spec (each in its own process), then writes all their files
// or, when one spec fails, none.
int run_generate(const GenerateArguments& arguments) {
    const std::vector<std::string> specs = distinct_files(arguments.specs);
    std::vector<ModelFiles> models;
    for (const auto& s : specs) {
        const std::optional<std::vector<std::pair<std::string, std::string>>> one = files_in_own_process(s, arguments.language);
        if (!one) return 1;  // said why
        models.push_back({one->front().first.substr(0, one->front().first.find('/')), *one});
    }
    check_distinct_models(specs, models, arguments.out);
    const WriteResult result = write_model_files(models, arguments.out);
    for (const std::string& path : result.written) std::cout << path << "\n";
    for (const std::string& path : result.removed)
        std::cerr << "ctrlgen: removed " << path << ": written by an earlier run, no longer generated from the spec\n";
    return 0;
}

// What analyze and eval take: one SPEC, --json, --flatness, --at and, for
// eval only, --set (analyze derives at the spec's parameter values).
struct InspectArguments {
    std::string spec;
    bool as_json = false;
    CompileOptions options;
    std::optional<std::string> at, set;
    std::string measure;  // --measure y1,y2: outputs whose observability analyze and eval show
};

InspectArguments inspect_arguments(const std::string& verb, const std::vector<std::string>& args) {
    InspectArguments parsed;
    std::vector<std::string> specs;
    parsed.options.keep_refusals = true;  // the plant is shown whatever its controllers
    for (size_t i = 0; i < args.size(); ++i) {
        const bool point_option = args[i] == "--at" || (verb == "eval" && args[i] == "--set");
        if (args[i] == "--json") parsed.as_json = true;
        else if (args[i] == "--flatness") parsed.options.flatness = true;
        else if (args[i] == "--measure") {
            if (i + 1 >= args.size() || args[i + 1].empty()) throw UsageError(verb + ": --measure needs output names y1,y2,...");
            if (!parsed.measure.empty()) throw UsageError(verb + ": --measure is given twice: give all its outputs in one --measure");
            parsed.measure = args[++i];
        }
        else if (point_option) {
            if (i + 1 >= args.size()) throw UsageError(verb + ": " + args[i] + " needs name=value,...");
            std::optional<std::string>& value = args[i] == "--at" ? parsed.at : parsed.set;
            if (value)
                throw UsageError(verb + ": " + args[i] + " is given twice: give all its values in one " + args[i] +
                                 " name=value,...");
            value = args[++i];
        } else if (!args[i].empty() && args[i][0] == '-') {
            throw UsageError(verb + ": unknown option `" + args[i] + "`");
        } else {
            specs.push_back(args[i]);
        }
    }
    if (specs.size() != 1) throw UsageError(verb + ": give exactly one SPEC");
    parsed.spec = specs[0];
    if (verb == "eval" && (!parsed.at || parsed.at->empty()))
        throw UsageError("eval: --at is required (states not given are 0: write --at x1=0 for the origin)");
    if (parsed.at && parsed.at->empty()) throw UsageError(verb + ": --at needs name=value,...");
    return parsed;
}

int run_analyze(const InspectArguments& arguments) {
    const Compiled c = compile_spec(arguments.spec, arguments.options);
    std::optional<cli::Point> at;
    if (arguments.at) at = cli::point_of(c.model, *arguments.at, "");
    nlohmann::json view = cli::analysis_view(c, at ? &*at : nullptr);
    view["observability"] = cli::observability_view(c.model, cli::measured_choices(c.model, arguments.measure, "analyze"));
    std::cout << (arguments.as_json ? view.dump(2) + "\n" : cli::analysis_text(view) + cli::observability_text(view["observability"]));
    return 0;
}

int run_eval(const InspectArguments& arguments) {
    const Compiled c = compile_spec(arguments.spec, arguments.options);
    // --at may also give the tracking laws' references, y_d0=..., by their names.
    std::vector<std::string> references;
    for (const Law& law : c.laws)
        for (const Reference& r : law.references)
            for (const GiNaC::realsymbol& derivative : r.derivatives) references.push_back(derivative.get_name());
    const cli::Point point = cli::point_of(c.model, *arguments.at, arguments.set.value_or(""), references);
    nlohmann::json view = cli::eval_view(c, point);
    view["observability"] = cli::observability_at_view(c.model, cli::measured_choices(c.model, arguments.measure, "eval"), point);
    std::cout << (arguments.as_json ? view.dump(2) + "\n" : cli::eval_text(view) + cli::observability_at_text(view["observability"]));
    return 0;
}

int run(int argc, char** argv) {
    std::vector<std::string> args(argv + 1, argv + argc);
    if (args.empty()) throw UsageError("no verb given");
    const std::string verb = args[0];
    args.erase(args.begin());
    if (verb == "--help" || verb == "-h" || verb == "help") {
        std::cout << kUsage;
        return 0;
    }
    if (verb == "--version" || verb == "version") {
        std::cout << "ctrlgen " << CTRLGEN_VERSION << "\n";
        return 0;
    }
    auto wants_help = [&] {
        for (const auto& a : args)
            if (a == "--help" || a == "-h") return true;
        return false;
    };
    if (verb == "generate") {
        if (wants_help()) return std::cout << kGenerateHelp, 0;
        return run_generate(generate_arguments(args));
    }
    if (verb == "analyze") {
        if (wants_help()) return std::cout << kAnalyzeHelp, 0;
        return run_analyze(inspect_arguments(verb, args));
    }
    if (verb == "eval") {
        if (wants_help()) return std::cout << kEvalHelp, 0;
        return run_eval(inspect_arguments(verb, args));
    }
    throw UsageError("unknown verb `" + verb + "`");
}

}  // namespace

// The printed form depends on the expressions only, not on GiNaC's term
// order (which follows addresses, and so the build and the run): the
// generator runs with address randomisation as it comes, and
// tests/test_determinism.cpp checks that every run and build writes the
// same bytes.
int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const UsageError& e) {
        std::cerr << "ctrlgen: " << e.what() << "\n" << kUsage;
        return 2;
    } catch (const SpecError& e) {
        std::cerr << e.what() << "\n";
        return 1;
    } catch (const OutputError& e) {
        std::cerr << "ctrlgen: " << e.what() << "\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "ctrlgen: internal error: " << e.what() << "\n";
        return 1;
    }
}
