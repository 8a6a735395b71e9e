// What a spec may call things. Every name of a spec is printed into the code
// of every backend; the backends' name policies (targets/name_policy.hpp)
// say which names each can hold in which role. The reader refuses a name
// that is not an identifier, that names a file too long to write, or that
// a policy reserves, with FILE:LINE, rather than emit a law that does not
// compile or, worse, compiles into another law.
#pragma once

#include "targets/name_policy.hpp"

#include <cstddef>
#include <string>

namespace ctrlgen {

// The longest file name the generator writes, in bytes: NAME_MAX of Linux's
// and macOS's file systems (and Windows' 255 characters). A model's name is
// the folder NAME/, a controller's the header NAME.hpp, which
// output_folder.cpp writes first under staged_file_name() next to it: that
// longer name is the one that must fit, and the reader refuses a name whose
// files could not be written (why_unusable()).
inline constexpr size_t kMaxFileName = 255;
// The most digits a process id has (a 32-bit pid_t), for the longest staged name.
inline constexpr size_t kMaxProcessIdDigits = 10;

// The temporary name of `file_name` while it is written (".model.hpp.ctrlgen-tmp-4711").
std::string staged_file_name(const std::string& file_name, const std::string& process_id);
// The longest file name a spec name gives in `role`: the folder for a model,
// the staged header for a controller; 0 for names that name no file.
size_t longest_file_name(const std::string& name, NameRole role);

// An identifier of C++ and C99 alike: letters, digits and underscores, not
// starting with a digit, with no double underscore and not an underscore
// and a capital (reserved to the implementation in both).
bool is_identifier(const std::string& name);

// Empty when `name` can be used in `role`; otherwise why not, as the end of a
// sentence that starts with the name ("is a C++ keyword", ...). A name a
// backend reserves gives the first backend's reason, names the others that
// reserve it ("; the C99 backend reserves it too") and ends "; rename it".
std::string why_unusable(const std::string& name, NameRole role);

}  // namespace ctrlgen
