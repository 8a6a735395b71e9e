// Same spec, same bytes: generation in several processes (GiNaC's term order
// changes from run to run, the emitter's must not), on specs/ and on random
// plants with bands, definitions and MIMO flat laws; all of specs/ in one
// process in several orders; and the checked-in generated/ equals what the
// generator makes of specs/ now.
#include "pipeline.hpp"
#include "random_specs.hpp"
#include "run_ctrlgen.hpp"
#include "support.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

namespace fs = std::filesystem;

namespace {

std::map<std::string, std::string> read_tree(const fs::path& root) {
    std::map<std::string, std::string> files;
    for (const auto& entry : fs::recursive_directory_iterator(root)) {
        if (!entry.is_regular_file()) continue;
        std::ifstream in(entry.path(), std::ios::binary);
        std::stringstream s;
        s << in.rdbuf();
        files[fs::relative(entry.path(), root).string()] = s.str();
    }
    return files;
}

std::string all_specs() {
    std::string list;
    for (const auto& entry : fs::directory_iterator(std::string(CTRLGEN_SOURCE_DIR) + "/specs"))
        if (entry.path().extension() == ".toml") list += " '" + entry.path().string() + "'";
    return list;
}

fs::path generate_into(const std::string& name) {
    const fs::path out = fs::path(CTRLGEN_TEST_OUTPUT_DIR) / name;
    fs::remove_all(out);
    const std::string command = std::string("'") + CTRLGEN_EXE + "' generate" + all_specs() + " -o '" + out.string() + "' > /dev/null";
    EXPECT_EQ(std::system(command.c_str()), 0) << command;
    return out;
}

}  // namespace

TEST(Determinism, SeveralProcessesWriteTheSameBytes) {
    const auto first = read_tree(generate_into("determinism_0"));
    ASSERT_FALSE(first.empty());
    for (int run = 1; run < 6; ++run) {
        const auto again = read_tree(generate_into("determinism_" + std::to_string(run)));
        ASSERT_EQ(again.size(), first.size());
        for (const auto& [path, content] : first) EXPECT_EQ(again.at(path), content) << path << " differs in run " << run;
    }
}

namespace {

// The command that rewrites generated/ (README.md).
const char* const kRegenerate = "cmake --build build --target regenerate";

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> lines;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    return lines;
}

// The head of a unified diff of `was` -> `now`: the lines both share at the
// start and the end are trimmed, and the first `shown` lines of the rest of
// each are printed, `-` for was and `+` for now, after one line of context.
std::string diff_head(const std::string& was, const std::string& now, const std::string& path, size_t shown = 5) {
    const std::vector<std::string> a = lines_of(was), b = lines_of(now);
    size_t start = 0;
    while (start < a.size() && start < b.size() && a[start] == b[start]) ++start;
    size_t end_a = a.size(), end_b = b.size();
    while (end_a > start && end_b > start && a[end_a - 1] == b[end_b - 1]) --end_a, --end_b;
    const size_t context = start > 0 ? 1 : 0;
    std::ostringstream out;
    out << "--- generated/" << path << " (checked in)\n+++ generated/" << path << " (the generator now)\n";
    out << "@@ -" << start + 1 - context << "," << end_a - start + context << " +" << start + 1 - context << ","
        << end_b - start + context << " @@\n";
    if (context) out << " " << a[start - 1] << "\n";
    for (size_t i = start; i < end_a && i < start + shown; ++i) out << "-" << a[i] << "\n";
    if (end_a - start > shown) out << "-... (" << end_a - start - shown << " more)\n";
    for (size_t i = start; i < end_b && i < start + shown; ++i) out << "+" << b[i] << "\n";
    if (end_b - start > shown) out << "+... (" << end_b - start - shown << " more)\n";
    return out.str();
}

}  // namespace

TEST(Determinism, DiffHeadShowsTheFirstDifferingLines) {
    const std::string was = "a\nb\nc\nd\ne\n", now = "a\nb\nC\nD\ne\n";
    EXPECT_EQ(diff_head(was, now, "m/x.hpp"),
              "--- generated/m/x.hpp (checked in)\n+++ generated/m/x.hpp (the generator now)\n"
              "@@ -2,3 +2,3 @@\n b\n-c\n-d\n+C\n+D\n");
    // A line added at the start, no context; and a long change cut at `shown` lines.
    EXPECT_EQ(diff_head("x\n", "new\nx\n", "p"), "--- generated/p (checked in)\n+++ generated/p (the generator now)\n@@ -1,0 +1,1 @@\n+new\n");
    std::string many_was, many_now;
    for (int i = 0; i < 9; ++i) many_was += "old" + std::to_string(i) + "\n", many_now += "new" + std::to_string(i) + "\n";
    const std::string head = diff_head(many_was, many_now, "p", 5);
    EXPECT_NE(head.find("-old4\n-... (4 more)\n+new0\n"), std::string::npos) << head;
    EXPECT_EQ(head.find("old5"), std::string::npos) << head;
    EXPECT_NE(head.find("+new4\n+... (4 more)\n"), std::string::npos) << head;
}

// A stale generated/ fails with, per stale file, the head of its diff and
// the command that fixes it.
TEST(Determinism, CheckedInGeneratedCodeIsUpToDate) {
    const auto fresh = read_tree(generate_into("golden"));
    const auto checked_in = read_tree(fs::path(CTRLGEN_SOURCE_DIR) / "generated");
    for (const auto& [path, content] : fresh) {
        const auto it = checked_in.find(path);
        ASSERT_NE(it, checked_in.end()) << "generated/" << path << " is missing: run `" << kRegenerate << "` and commit it";
        EXPECT_TRUE(it->second == content) << "generated/" << path << " is stale: run `" << kRegenerate << "` and commit. It begins to differ:\n"
                                           << diff_head(it->second, content, path);
    }
    for (const auto& [path, content] : checked_in)
        EXPECT_TRUE(fresh.count(path)) << "generated/" << path << " comes from no spec in specs/: remove it (`" << kRegenerate
                                       << "` removes what it wrote itself) and commit";
}

// Random plants (random_specs.hpp: definitions, a band around a factor of the
// law, a MIMO flat law) and the textbook reproducers of tests/determinism/,
// each generated in 20 processes with address randomisation on: one output
// per spec. specs/ never produced the sums whose sign GiNaC picks by term
// order inside the choices of the printed form; these do (the ball and beam's
// io.hpp came out in two byte forms in 2 of 30 runs, 4 of 20 random specs did).
TEST(Determinism, RandomSpecsGiveTheSameBytesInTwentyProcesses) {
    ASSERT_TRUE(ctrlgen::test::address_randomisation_on())
        << "address randomisation is off (randomize_va_space 0 or setarch -R): the runs could not differ";
    const ctrlgen::test::ScratchDir dir;
    std::vector<std::string> specs;
    ctrlgen::test::RandomSpec random(1907);
    for (int i = 0; i < 6; ++i) specs.push_back(dir.write("random_" + std::to_string(i) + ".toml", random.make(i)));
    for (const char* name : {"ball_beam", "cart_pole", "cstr", "pmsm_dq"})
        specs.push_back(std::string(CTRLGEN_SOURCE_DIR) + "/tests/determinism/" + name + ".toml");
    constexpr int kRuns = 20;
    for (const std::string& spec : specs) {
        std::map<std::string, std::string> first;
        for (int run = 0; run < kRuns; ++run) {
            const std::string out = dir.file("out_" + std::to_string(run));
            fs::remove_all(out);
            const ctrlgen::test::RunResult r = ctrlgen::test::run_ctrlgen({"generate", spec, "-o", out});
            ASSERT_EQ(r.exit_code, 0) << spec << ": " << r.err << "\n" << ctrlgen::test::file_bytes(spec);
            const auto files = read_tree(out);
            if (run == 0) {
                first = files;
                // model.hpp, derivation.md and one header per [[controller]].
                const std::string text = ctrlgen::test::file_bytes(spec);
                size_t controllers = 0;
                for (size_t at = text.find("[[controller]]"); at != std::string::npos; at = text.find("[[controller]]", at + 1)) ++controllers;
                ASSERT_EQ(first.size(), 2u + controllers) << spec;
                continue;
            }
            ASSERT_EQ(files.size(), first.size()) << spec;
            for (const auto& [path, content] : first)
                EXPECT_EQ(files.at(path), content) << path << " differs in run " << run << " of " << spec << ":\n" << ctrlgen::test::file_bytes(spec);
        }
    }
}

namespace {

using Files = std::map<std::string, std::string>;

std::vector<std::string> spec_paths() {
    std::vector<std::string> specs;
    for (const auto& entry : fs::directory_iterator(std::string(CTRLGEN_SOURCE_DIR) + "/specs"))
        if (entry.path().extension() == ".toml") specs.push_back(entry.path().string());
    std::sort(specs.begin(), specs.end());
    return specs;
}

// Every spec compiled and its files generated in this process, in `order`.
Files generate_in_process(const std::vector<std::string>& order) {
    Files files;
    for (const std::string& spec : order)
        for (auto& [path, text] : ctrlgen::generated_files(ctrlgen::compile_spec(spec))) files[path] = std::move(text);
    return files;
}

// The files as one byte string (path, size, text per file) for the re-executed copy to hand back.
std::string serialised(const Files& files) {
    std::string out;
    for (const auto& [path, text] : files) out += path + "\n" + std::to_string(text.size()) + "\n" + text;
    return out;
}
Files deserialised(const std::string& bytes) {
    Files files;
    for (size_t at = 0; at < bytes.size();) {
        const size_t path_end = bytes.find('\n', at), size_end = bytes.find('\n', path_end + 1);
        const size_t size = std::stoul(bytes.substr(path_end + 1, size_end - path_end - 1));
        files[bytes.substr(at, path_end - at)] = bytes.substr(size_end + 1, size);
        at = size_end + 1 + size;
    }
    return files;
}

void expect_same(const Files& got, const Files& first, const std::string& what) {
    ASSERT_EQ(got.size(), first.size()) << what;
    for (const auto& [path, text] : first) EXPECT_TRUE(got.at(path) == text) << path << " differs " << what;
}

}  // namespace

// All specs of specs/ compiled, and their files generated, in ONE process, in
// four orders (forward, reverse, two fixed-seed shuffles), then once more in a
// re-executed copy of this binary whose environment is 64 KiB larger (the
// stack, and with it every address the kernel randomises relative to it,
// moves): every order gives byte-identical files. GiNaC numbers symbols in
// the order they are made and orders terms by those numbers and by
// addresses, so a spec compiled after others sees other serial numbers and
// term orders than alone; no generated byte may follow them. Address
// randomisation is on on this machine (/proc/sys/kernel/randomize_va_space
// is 2; the test refuses to run with it off). It is what lets `generate`
// compile in one process; it forks per spec only to isolate crashes
// (cli/main.cpp, files_in_own_process()).
TEST(Determinism, AllSpecsInOneProcessInFourOrders) {
    const std::vector<std::string> forward = spec_paths();
    if (const char* dump = std::getenv("CTRLGEN_DETERMINISM_DUMP")) {  // the re-executed copy
        std::ofstream(dump, std::ios::binary) << serialised(generate_in_process(forward));
        return;
    }
    ASSERT_TRUE(ctrlgen::test::address_randomisation_on())
        << "address randomisation is off (randomize_va_space 0 or setarch -R): the orders could not differ in addresses";
    ASSERT_GE(forward.size(), 20u);
    std::vector<std::pair<std::string, std::vector<std::string>>> orders = {{"forward", forward},
                                                                            {"reverse", {forward.rbegin(), forward.rend()}}};
    for (unsigned seed : {24u, 1207u}) {
        std::vector<std::string> shuffled = forward;
        std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(seed));
        orders.push_back({"shuffled with seed " + std::to_string(seed), shuffled});
    }
    const Files first = generate_in_process(orders[0].second);
    ASSERT_GE(first.size(), 3 * forward.size());  // model.hpp, derivation.md and a header per spec at least
    for (size_t k = 1; k < orders.size(); ++k) expect_same(generate_in_process(orders[k].second), first, "in order " + orders[k].first);

    const ctrlgen::test::ScratchDir dir;
    const std::string dump = dir.file("files");
    const std::string command = "CTRLGEN_DETERMINISM_DUMP=" + ctrlgen::test::shell_quoted(dump) + " CTRLGEN_DETERMINISM_PADDING=" +
                                std::string(65536, 'x') + " " + ctrlgen::test::shell_quoted(fs::read_symlink("/proc/self/exe").string()) +
                                " --gtest_filter=Determinism.AllSpecsInOneProcessInFourOrders > /dev/null";
    ASSERT_EQ(std::system(command.c_str()), 0) << "the re-executed copy failed";
    expect_same(deserialised(ctrlgen::test::file_bytes(dump)), first, "in the re-executed copy with a larger environment");
}
