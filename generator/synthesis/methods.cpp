#include "synthesis/methods.hpp"

#include <map>

namespace ctrlgen {

namespace {
using Method = Law (*)(const Model&, const ControllerRequest&, Analyses&);
const std::map<std::string, Method>& registry() {
    static const std::map<std::string, Method> methods = {
        {"io_linearization", &io_linearization},
        {"flat_linearization", &flat_linearization},
        {"adaptive_output_backstepping", &adaptive_output_backstepping},
        {"pid", &pid},
        {"output_feedback_backstepping", &output_feedback_backstepping},
    };
    return methods;
}
}  // namespace

std::vector<std::string> method_names() {
    std::vector<std::string> names;
    for (const auto& [name, method] : registry()) names.push_back(name);
    return names;
}

Law synthesise(const Model& model, const ControllerRequest& request, Analyses& analyses) {
    const auto it = registry().find(request.method);
    if (it == registry().end()) {
        std::string known;
        for (const std::string& n : method_names()) known += (known.empty() ? "`" : ", `") + n + "`";
        throw SpecError(request.method_where, "[[controller]] `" + request.name + "`: key `method`: unknown method `" +
                                                  request.method + "` (known: " + known + ")");
    }
    return it->second(model, request, analyses);
}

Law synthesise(const Model& model, const ControllerRequest& request) {
    Analyses analyses(model);
    return synthesise(model, request, analyses);
}

}  // namespace ctrlgen
