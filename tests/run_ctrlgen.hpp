// Running the built ctrlgen executable from a test (test_cli, and the
// end-to-end cases of test_spec_errors): its exit code, stdout and stderr, and
// scratch folders that clean up after themselves.
#pragma once

#include <fcntl.h>
#include <sys/personality.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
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

// Whether processes started from here get randomised addresses (the kernel's
// randomize_va_space above 0, and this process not run under `setarch -R`,
// whose persona its children inherit): GiNaC's term order follows addresses,
// so the determinism tests compare runs that must be able to differ.
inline bool address_randomisation_on() {
    std::ifstream in("/proc/sys/kernel/randomize_va_space");
    int level = 0;
    in >> level;
    return level > 0 && (::personality(0xffffffff) & ADDR_NO_RANDOMIZE) == 0;
}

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

// run_ctrlgen in a process of this test's own making: `prepare` runs in it
// just before it becomes ctrlgen (to set a resource limit, say), `watch`
// here about every millisecond while ctrlgen runs, with its process id (to
// signal what it forks, say).
inline RunResult run_ctrlgen_watched(const std::vector<std::string>& args, const std::function<void()>& prepare,
                                     const std::function<void(pid_t)>& watch) {
    const ScratchDir capture;
    std::vector<std::string> words = {CTRLGEN_EXE};
    words.insert(words.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& w : words) argv.push_back(w.data());
    argv.push_back(nullptr);
    const std::string out = capture.file("stdout"), err = capture.file("stderr");
    const pid_t pid = ::fork();
    if (pid == 0) {
        const int out_fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
        const int err_fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
        if (out_fd < 0 || err_fd < 0 || ::dup2(out_fd, 1) < 0 || ::dup2(err_fd, 2) < 0) ::_exit(127);
        prepare();
        ::execv(argv[0], argv.data());
        ::_exit(127);
    }
    RunResult run;
    if (pid < 0) return run;
    int status = 0;
    while (::waitpid(pid, &status, WNOHANG) == 0) {
        watch(pid);
        ::usleep(1000);
    }
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    run.out = file_bytes(out);
    run.err = file_bytes(err);
    return run;
}

}  // namespace ctrlgen::test
