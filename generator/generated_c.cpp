#include "generated_c.hpp"

#include "lower/lower.hpp"
#include "print/c_printer.hpp"
#include "print/python_bindings.hpp"

namespace ctrlgen {

std::vector<const lower::Module*> used_modules(const lower::Module& module, const std::vector<lower::Module>& observers) {
    std::vector<const lower::Module*> used;
    for (const std::string& name : module.uses)
        for (const lower::Module& o : observers)
            if (o.law == name) used.push_back(&o);
    return used;
}

std::vector<std::pair<std::string, std::string>> generated_c_files(const Compiled& compiled) {
    // The C++ files first: their checks (refusals, printable numbers) are the C files' too, and the
    // derivation report is the same for both.
    const std::vector<std::pair<std::string, std::string>> cpp = generated_files(compiled);
    const std::string folder = compiled.model.name + "/";
    std::vector<std::pair<std::string, std::string>> files;
    const lower::Module model = lower::lower_model(compiled.model);
    for (auto& [name, text] : print::print_c(model)) files.emplace_back(folder + name, std::move(text));
    // Each observer, then each law (a loop's step() calls its observer's update()).
    std::vector<lower::Module> observers;
    for (const Observer& o : compiled.observers) observers.push_back(lower::lower_observer(compiled.model, o));
    for (const lower::Module& o : observers)
        for (auto& [name, text] : print::print_c(o, &model)) files.emplace_back(folder + name, std::move(text));
    // Each law as the C++ header prints it: after the passes over the Law (printed_law(), factor_sums).
    for (const Law& law : compiled.laws) {
        const lower::Module module = lower::lower_law(compiled.model, printed_law(compiled.model, law));
        for (auto& [name, text] : print::print_c(module, &model, used_modules(module, observers)))
            files.emplace_back(folder + name, std::move(text));
    }
    for (const auto& [path, text] : cpp)
        if (path == folder + "derivation.md") files.emplace_back(path, text);
    return files;
}

std::vector<std::pair<std::string, std::string>> generated_python_files(const Compiled& compiled) {
    std::vector<std::pair<std::string, std::string>> files = generated_files(compiled);
    const lower::Module model = lower::lower_model(compiled.model);
    std::vector<lower::Module> observers, laws;
    for (const Observer& o : compiled.observers) observers.push_back(lower::lower_observer(compiled.model, o));
    for (const Law& law : compiled.laws) laws.push_back(lower::lower_law(compiled.model, printed_law(compiled.model, law)));
    std::vector<const lower::Module*> observer_modules, law_modules;
    for (const lower::Module& o : observers) observer_modules.push_back(&o);
    for (const lower::Module& l : laws) law_modules.push_back(&l);
    files.emplace_back(compiled.model.name + "/python_module.cpp", print::python_module_source(model, observer_modules, law_modules));
    return files;
}

}  // namespace ctrlgen
