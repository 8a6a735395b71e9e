// Same spec, same bytes: generation in several processes (GiNaC's term order
// changes from run to run, the emitter's must not), and the checked-in
// generated/ equals what the generator makes of specs/ now.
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
