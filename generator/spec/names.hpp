// What a spec may call things. Every name of a spec is printed into C++ (the
// model's namespace, a controller's namespace and header, a field of
// Params, an enumerator of state::, input::, ...), so a name must be one
// that C++ reads as that thing and nothing else: not a keyword, not a macro
// of the headers generated code includes, not an identifier the generated
// code declares itself in the same scope. The reader refuses the others with
// FILE:LINE rather than emit a law that does not compile or, worse, compiles
// into another law.
#pragma once

#include <cstddef>
#include <string>

namespace ctrlgen {

// Where a spec name ends up in generated code.
enum class NameRole {
    model,       // the namespace of everything generated, at global scope
    controller,  // a namespace inside the model's, and the header's file name
    parameter,   // a field of the struct Params
    quantity,    // state, input, disturbance, output, definition: an enumerator or a spec-only name
};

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

// A C++ identifier that is not a keyword nor reserved to the implementation
// (double underscore, or underscore and capital).
bool is_cpp_identifier(const std::string& name);

// Empty when `name` can be used in `role`; otherwise why not, as the end of a
// sentence that starts with the name ("is a C++ keyword", ...).
std::string why_unusable(const std::string& name, NameRole role);

}  // namespace ctrlgen
