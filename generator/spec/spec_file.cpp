#include "spec/spec_file.hpp"

#include <toml++/toml.h>

#include <cerrno>
#include <cstring>
#include <fstream>

#include <sys/stat.h>

namespace ctrlgen {

namespace {

// What a file that is not a regular one is, for the message.
const char* kind_of(mode_t mode) {
    if (S_ISDIR(mode)) return "a directory";
    if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
    if (S_ISCHR(mode)) return "a character device";
    if (S_ISBLK(mode)) return "a block device";
    if (S_ISSOCK(mode)) return "a socket";
    return "not a regular file";
}

[[noreturn]] void refuse(const std::string& path, const std::string& why) { throw SpecError({path, 0}, why); }

const std::string kLimit = std::to_string(kMaxSpecBytes >> 20) + " MiB";

}  // namespace

// stat() first: opening a FIFO blocks until a writer comes, and a device
// such as /dev/zero never ends.
std::string read_spec_text(const std::string& path) {
    struct stat status {};
    if (::stat(path.c_str(), &status) != 0) refuse(path, std::string("cannot open the spec file: ") + std::strerror(errno));
    if (!S_ISREG(status.st_mode))
        refuse(path, std::string("cannot read the spec file: it is ") + kind_of(status.st_mode) +
                         ", not a regular file");
    if (static_cast<std::size_t>(status.st_size) > kMaxSpecBytes)
        refuse(path, "the spec file is " + std::to_string(status.st_size) + " bytes, more than the " + kLimit +
                         " a spec may have (a spec is a hand-written TOML text)");
    std::ifstream in(path, std::ios::binary);
    if (!in) refuse(path, std::string("cannot open the spec file: ") + std::strerror(errno));
    // Read one byte more than the bound: a file that grew after stat() is refused too.
    std::string text(kMaxSpecBytes + 1, '\0');
    in.read(text.data(), static_cast<std::streamsize>(text.size()));
    if (in.bad()) refuse(path, std::string("cannot read the spec file: ") + std::strerror(errno));
    text.resize(static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxSpecBytes)
        refuse(path, "the spec file grew past the " + kLimit + " a spec may have while it was read");
    return text;
}

Location model_name_location(const std::string& path) {
    try {
        const toml::table root = toml::parse(read_spec_text(path), path);
        if (const toml::node* name = root.get("name")) return {path, static_cast<int>(name->source().begin.line)};
    } catch (const std::exception&) {
        // The spec compiled a moment ago; if it cannot be read now, the file alone still says which.
    }
    return {path, 0};
}

}  // namespace ctrlgen
