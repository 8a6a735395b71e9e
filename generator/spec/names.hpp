// What a spec may call things. Every name of a spec is printed into C++ (the
// model's namespace, a controller's namespace and header, a field of
// Params, an enumerator of state::, input::, ...), so a name must be one
// that C++ reads as that thing and nothing else: not a keyword, not a macro
// of the headers generated code includes, not an identifier the generated
// code declares itself in the same scope. The reader refuses the others with
// FILE:LINE rather than emit a law that does not compile or, worse, compiles
// into another law.
#pragma once

#include <string>

namespace ctrlgen {

// Where a spec name ends up in generated code.
enum class NameRole {
    model,       // the namespace of everything generated, at global scope
    controller,  // a namespace inside the model's, and the header's file name
    parameter,   // a field of the struct Params
    quantity,    // state, input, disturbance, output, definition: an enumerator or a spec-only name
};

// A C++ identifier that is not a keyword nor reserved to the implementation
// (double underscore, or underscore and capital).
bool is_cpp_identifier(const std::string& name);

// Empty when `name` can be used in `role`; otherwise why not, as the end of a
// sentence that starts with the name ("is a C++ keyword", ...).
std::string why_unusable(const std::string& name, NameRole role);

}  // namespace ctrlgen
