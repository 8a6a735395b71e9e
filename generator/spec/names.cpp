#include "spec/names.hpp"

#include <fmt/format.h>

#include <cctype>

namespace ctrlgen {

bool is_identifier(const std::string& name) {
    if (name.empty()) return false;
    if (!(std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_')) return false;
    for (char c : name)
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
    // Names with a double underscore or _Capital are reserved to the implementation.
    if (name.find("__") != std::string::npos) return false;
    if (name.size() > 1 && name[0] == '_' && std::isupper(static_cast<unsigned char>(name[1]))) return false;
    return true;
}

std::string staged_file_name(const std::string& file_name, const std::string& process_id) {
    return "." + file_name + ".ctrlgen-tmp-" + process_id;
}

size_t longest_file_name(const std::string& name, NameRole role) {
    switch (role) {
    case NameRole::model: return name.size();  // the folder NAME/, made as it is
    case NameRole::controller: return staged_file_name(name + ".hpp", std::string(kMaxProcessIdDigits, '9')).size();
    default: return 0;
    }
}

namespace {

std::string too_long(const std::string& name, NameRole role) {
    const size_t longest = longest_file_name(name, role);
    if (longest <= kMaxFileName) return {};
    const size_t most = name.size() - (longest - kMaxFileName);
    if (role == NameRole::model)
        return fmt::format("is {} characters long: a model's name is its folder's, at most {} characters (the longest "
                           "file name a file system holds)", name.size(), most);
    return fmt::format("is {} characters long: a controller's name can be at most {} characters (its header NAME.hpp "
                       "is written first as {}, and a file name holds at most {} bytes)",
                       name.size(), most, staged_file_name("NAME.hpp", "PID"), kMaxFileName);
}

}  // namespace

std::string why_unusable(const std::string& name, NameRole role) {
    if (!is_identifier(name)) return "is not a C++ identifier";
    if (std::string length = too_long(name, role); !length.empty()) return length;
    const std::optional<NameClash> clash = name_clash(name, role);
    if (!clash) return {};
    std::string why = clash->reason;
    for (const std::string& other : clash->also) why += "; the " + other + " backend reserves it too";
    return why + "; rename it";
}

}  // namespace ctrlgen
