// What each backend's generated code can call a thing. Every name of a spec
// is printed into the generated code of every backend (C++: namespaces,
// enumerators, struct fields; C99: prefixes, struct members, locals), so a
// name must be one that each language reads as that thing and nothing else:
// not a keyword, not a macro of the headers the code includes, not an
// identifier the code or those headers declare in the same scope. One policy
// per backend says which names it cannot hold in which role, and why; the
// spec reader asks every policy (spec/names.hpp) and refuses a name any of
// them reserves, with FILE:LINE, rather than emit code that does not compile
// or, worse, compiles into another law.
//
// A leaf module: it knows names and languages, no stage of the pipeline.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace ctrlgen {

// The part a name plays, which decides the scope it lands in. In C++ every
// role but the model's is inside the model's namespace; in C99 there are no
// namespaces, so the model's and the controller's names are prefixes of
// every file-scope identifier (`MODEL_CONTROLLER_evaluate_d`), and the
// parameters, states, inputs, disturbances, outputs and definitions are
// struct members (Params, Reference, Memory) or parts of prefixed
// enumerators, which only a keyword or a macro can clash with; a definition
// is never printed by name (the lowering writes it out). `local` is no spec
// name's role: it is a name the lowering declares as a local or argument of
// a generated function (a law's signal, a controller state's next_ and mid_
// values), which in C also hides a function of the same name that the
// function calls; the lowering asks the policies for those.
enum class NameRole {
    model,        // C++: a namespace at global scope; C99: the prefix and a file-scope name; the folder NAME/
    controller,   // C++: a namespace in the model's; C99: part of the prefix; the header's file name
    parameter,    // a field of the struct Params
    state,        // an enumerator of state:: (C99: a prefixed enumerator, a Memory member)
    input,        // an enumerator of input::
    disturbance,  // an enumerator of disturbance::
    output,       // an enumerator of output::, a field of Reference
    definition,   // spec-only: written out where it is used
    local,        // a local or argument of a generated function (the lowering's, not the reader's)
};

// The role as the spec names it: "model", "[[controller]]", "parameter", ...
const char* role_text(NameRole role);

struct NamePolicy {
    const char* backend;  // "C++", "C99"
    // Empty when the backend's code can hold `name` (a syntactic identifier)
    // in `role`; otherwise why not, the end of a sentence that starts with
    // the name: "is a macro of <math.h>, which the C99 backend's code includes".
    std::string (*why_reserved)(const std::string& name, NameRole role);
};

// One policy per backend, the C++ backend's first.
const std::vector<NamePolicy>& name_policies();

struct NameClash {
    std::string backend;             // the first backend that reserves the name
    std::string reason;              // its why_reserved()
    std::vector<std::string> also;   // the other backends that reserve it
};

// Which backends reserve `name` in `role`; nullopt when every backend can
// hold it.
std::optional<NameClash> name_clash(const std::string& name, NameRole role);

}  // namespace ctrlgen
