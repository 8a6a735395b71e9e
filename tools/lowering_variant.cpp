// ctrlgen_lowering_variant DECISION DIR SPEC...: writes DIR/NAME/model.hpp and
// DIR/NAME/CONTROLLER.hpp of each SPEC with one of the lowering's decisions
// that save operations turned off (lower/program.hpp, LoweringOptions:
// cost_driven_rewrites, parameter_grouping, shared_temporaries,
// shared_reciprocals, paired_reciprocals, grouped_inputs, shared_selection), or with all of
// them on (`none`). For tools/pass_cost.sh, which measures what each
// decision saves on the target; not a way to generate code for use.
#include "lower/lower.hpp"
#include "pipeline.hpp"
#include "print/cpp_header.hpp"

#include <filesystem>
#include <fstream>
#include <iostream>

int main(int argc, char** argv) {
    if (argc < 4) {
        std::cerr << "usage: ctrlgen_lowering_variant DECISION|none DIR SPEC...\n";
        return 2;
    }
    ctrlgen::lower::LoweringOptions options;
    const std::string decision = argv[1];
    if (decision != "none") {
        bool* option = ctrlgen::lower::lowering_option(options, decision);
        if (!option) {
            std::cerr << "ctrlgen_lowering_variant: no decision `" << decision << "`\n";
            return 2;
        }
        *option = false;
    }
    try {
        for (int i = 3; i < argc; ++i) {
            const ctrlgen::Compiled compiled = ctrlgen::compile_spec(argv[i]);
            const std::filesystem::path folder = std::filesystem::path(argv[2]) / compiled.model.name;
            std::filesystem::create_directories(folder);
            std::ofstream(folder / "model.hpp") << ctrlgen::cpp_model_header(ctrlgen::lower::lower_model(compiled.model, options));
            for (const ctrlgen::Law& law : compiled.laws)
                std::ofstream(folder / (law.name + ".hpp"))
                    << ctrlgen::cpp_law_header(ctrlgen::lower::lower_law(compiled.model, ctrlgen::printed_law(compiled.model, law), options));
        }
    } catch (const std::exception& e) {
        std::cerr << e.what() << "\n";
        return 1;
    }
    return 0;
}
