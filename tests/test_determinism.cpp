// Same spec, same bytes: generation in several processes (GiNaC's term order
// changes from run to run, the emitter's must not), on specs/ and on random
// plants with bands, definitions and MIMO flat laws, and the checked-in
// generated/ equals what the generator makes of specs/ now.
#include "random_specs.hpp"
#include "run_ctrlgen.hpp"
#include "support.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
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

TEST(Determinism, CheckedInGeneratedCodeIsUpToDate) {
    const auto fresh = read_tree(generate_into("golden"));
    const auto checked_in = read_tree(fs::path(CTRLGEN_SOURCE_DIR) / "generated");
    for (const auto& [path, content] : fresh) {
        const auto it = checked_in.find(path);
        ASSERT_NE(it, checked_in.end()) << "generated/" << path << " is missing: run `cmake --build BUILD --target regenerate`";
        EXPECT_EQ(it->second, content) << "generated/" << path
                                       << " is stale: run `cmake --build BUILD --target regenerate` and commit";
    }
    for (const auto& [path, content] : checked_in)
        EXPECT_TRUE(fresh.count(path)) << "generated/" << path << " comes from no spec in specs/";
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
