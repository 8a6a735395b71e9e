// Running the built ctrlgen executable from a test (test_cli, and the
// end-to-end cases of test_spec_errors): its exit code, stdout and stderr, and
// scratch folders that clean up after themselves.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace ctrlgen::test {

// A fresh, empty folder under the system's temp folder, removed with its
// contents at the end of the scope. The process id keeps parallel test
// processes (ctest -j) apart.
class ScratchDir {
public:
    ScratchDir() {
        static int counter = 0;
        path_ = std::filesystem::temp_directory_path() /
                ("ctrlgen-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
        std::filesystem::remove_all(path_);
        std::filesystem::create_directories(path_);
    }
    ~ScratchDir() {
        std::error_code ignored;
        std::filesystem::remove_all(path_, ignored);
    }
    ScratchDir(const ScratchDir&) = delete;
    ScratchDir& operator=(const ScratchDir&) = delete;

    std::string path() const { return path_.string(); }
    std::string file(const std::string& name) const { return (path_ / name).string(); }
    bool is_empty() const { return std::filesystem::is_empty(path_); }

    // Writes the bytes unchanged (NULs and invalid UTF-8 included); returns the path.
    std::string write(const std::string& name, const std::string& bytes) const {
        std::ofstream(file(name), std::ios::binary) << bytes;
        return file(name);
    }

private:
    std::filesystem::path path_;
};

inline std::string file_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream buffer;
    buffer << in.rdbuf();
    return buffer.str();
}

// Single-quoted for sh: the arguments reach ctrlgen exactly as given.
inline std::string shell_quoted(const std::string& s) {
    std::string out = "'";
    for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}

struct RunResult {
    int exit_code = -1;  // 128 + the signal when the process crashed, as a shell reports it
    std::string out;
    std::string err;
};

// CTRLGEN_EXE with `args`, stdout and stderr captured separately.
inline RunResult run_ctrlgen(const std::vector<std::string>& args) {
    const ScratchDir capture;
    std::string command = shell_quoted(CTRLGEN_EXE);
    for (const std::string& a : args) command += " " + shell_quoted(a);
    command += " >" + shell_quoted(capture.file("stdout")) + " 2>" + shell_quoted(capture.file("stderr"));
    const int status = std::system(command.c_str());
    RunResult run;
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    run.out = file_bytes(capture.file("stdout"));
    run.err = file_bytes(capture.file("stderr"));
    return run;
}

}  // namespace ctrlgen::test
