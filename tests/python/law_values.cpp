// law_values DIR [POINTS]: the C++ values the Python bindings are checked
// against (tests/python/test_bindings.py), bit for bit in double. For every
// spec of generated/ (tests/generated_code.cmake's X-macros), POINTS
// (default 10^4) states of its operating region (tests/allocation/regions.hpp)
// with inputs and disturbances, and per point:
//   DIR/SPEC.model.bin  x, u, d, rate(p, x, u, d), outputs(p, x)
//   DIR/SPEC.LAW.bin    measure(p, x), evaluate(p, c, y, memory).u and its mode,
//                       from the law's initial memory, Params and Gains their defaults
// as raw doubles (the mode as a double), row after row.
#include "allocation/regions.hpp"

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

using ctrlgen::test::Sequence;

class Rows {
public:
    explicit Rows(const std::string& path) : file_(std::fopen(path.c_str(), "wb")) {
        if (!file_) std::perror(path.c_str()), std::exit(1);
    }
    ~Rows() { std::fclose(file_); }
    Rows(const Rows&) = delete;
    Rows& operator=(const Rows&) = delete;
    template <class V>
    void put(const V& v) { std::fwrite(v.data, sizeof(double), static_cast<size_t>(V::size()), file_); }
    void put(double v) { std::fwrite(&v, sizeof v, 1, file_); }

private:
    std::FILE* file_;
};

}  // namespace

int main(int argc, char** argv) {
    if (argc < 2) return std::fprintf(stderr, "usage: law_values DIR [POINTS]\n"), 2;
    const std::string dir = argv[1];
    const int points = argc > 2 ? std::atoi(argv[2]) : 10000;
    using namespace ctrlgen::test;
#define MODEL_VALUES(spec)                                                                   \
    {                                                                                       \
        Rows rows(dir + "/" #spec ".model.bin");                                            \
        Sequence s;                                                                         \
        const spec::Params<double> p{};                                                     \
        for (int i = 0; i < points; ++i) {                                                  \
            const auto x = spec##_region<double>(s);                                        \
            const auto u = uniform_vector<spec::InputVector<double>>(s, kMaxVoltage);       \
            const auto d = uniform_vector<spec::DisturbanceVector<double>>(s, kMaxForce);   \
            rows.put(x), rows.put(u), rows.put(d), rows.put(spec::rate(p, x, u, d));        \
            rows.put(spec::outputs(p, x));                                                  \
        }                                                                                   \
    }
    CTRLGEN_FOR_EACH_MODEL(MODEL_VALUES)
#define LAW_VALUES(spec, controller)                                                        \
    {                                                                                       \
        Rows rows(dir + "/" #spec "." #controller ".bin");                                  \
        Sequence s;                                                                         \
        const spec::Params<double> p{};                                                     \
        const spec::controller::Gains<double> c{};                                          \
        for (int i = 0; i < points; ++i) {                                                  \
            const auto y = spec::controller::measure(p, spec##_region<double>(s));          \
            spec::controller::ControllerMemory<double> memory{};                            \
            const auto out = spec::controller::evaluate(p, c, y, memory);                   \
            rows.put(y), rows.put(out.u), rows.put(static_cast<double>(out.mode));          \
        }                                                                                   \
    }
    CTRLGEN_FOR_EACH_CONTROLLER(LAW_VALUES)
    return 0;
}
