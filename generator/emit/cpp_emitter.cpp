// The C++ backend's driver: the lowering (lower/lower.hpp) makes every
// decision, the C++ printer (print/cpp_header.hpp) spells it.
#include "emit/cpp_emitter.hpp"

#include "lower/lower.hpp"
#include "print/cpp_header.hpp"

namespace ctrlgen {

std::string spec_identity(const Model& model) { return lower::spec_identity(model); }

std::string generated_banner(const Model& model) { return cpp_banner(spec_identity(model)); }

std::string model_header(const Model& model) { return cpp_model_header(lower::lower_model(model)); }

std::string controller_header(const Model& model, const Law& law) { return cpp_law_header(lower::lower_law(model, law)); }

std::string observer_header(const Model& model, const Observer& observer) {
    return cpp_observer_header(lower::lower_observer(model, observer));
}

}  // namespace ctrlgen
