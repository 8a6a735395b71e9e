// The mass-matrix form (docs/spec-format.md, [[mass_matrix]]) on the 3-link
// planar arm of specs/planar_arm3.toml: the spec's Coriolis and gravity terms
// against the Christoffel symbols and potential of its M, the plant's rates
// (symbolic and generated, double and float) against a numeric solve with M,
// computed torque against the general linearising law and M v + n, and the
// closed loop; and the reader's errors for a bad block.
#include "planar_arm3/computed_torque.hpp"
#include "planar_arm3/model.hpp"
#include "spec/parse.hpp"
#include "support.hpp"
#include "symbolic/definition.hpp"
#include "symbolic/numeric_form.hpp"
#include "synthesis/linearizing.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include <random>

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::close;
using ctrlgen::test::compiled;

namespace {

const Compiled& arm() { return compiled("planar_arm3.toml"); }

ex named(const Model& m, const std::string& name) {
    for (const Definition& d : m.definitions)
        if (d.name == name) return d.expr;
    for (const MatrixDefinition& d : m.matrices)
        if (d.name == name) throw std::logic_error("a matrix");
    const Variable* v = m.find(name);
    if (!v) throw std::runtime_error("no " + name);
    return v->symbol;
}

struct ArmPoint {
    std::vector<double> x, u;
    lst substitution;
};

ArmPoint random_point(const Model& m, std::mt19937& random) {
    std::uniform_real_distribution<double> angle(-3.1, 3.1), rate(-3, 3), torque(-5, 5);
    ArmPoint p;
    p.substitution = m.parameter_values();
    for (size_t i = 0; i < 6; ++i) {
        p.x.push_back(i < 3 ? angle(random) : rate(random));
        p.substitution.append(m.states[i].symbol == p.x.back());
    }
    for (size_t j = 0; j < 3; ++j) {
        p.u.push_back(torque(random));
        p.substitution.append(m.inputs[j].symbol == p.u.back());
    }
    return p;
}

Eigen::Matrix3d mass_at(const Model& m, const lst& point) {
    Eigen::Matrix3d M;
    for (unsigned i = 0; i < 3; ++i)
        for (unsigned j = 0; j < 3; ++j) M(i, j) = value_at(m.mass_matrix_blocks[0].M(i, j), point);
    return M;
}

Eigen::Vector3d forces_at(const Model& m, const lst& point) {
    Eigen::Vector3d F;
    for (unsigned i = 0; i < 3; ++i) F(i) = value_at(m.mass_matrix_blocks[0].forces(i, 0), point);
    return F;
}

}  // namespace

// c_i = sum_jk Gamma_ijk w_j w_k, Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i)/2,
// derived here through the spec's definitions; G = dV/dq.
TEST(MassMatrix, ArmSpecCoriolisAndGravityAreThoseOfItsM) {
    const Model& m = arm().model;
    const matrix& M = m.mass_matrix_blocks.at(0).M;
    // As ex, not copies of `symbol`: a copy would slice the realsymbol into a
    // symbol that GiNaC's has() no longer matches.
    std::vector<ex> q, w;
    for (int i = 0; i < 3; ++i) q.push_back(m.states[i].symbol), w.push_back(m.states[i + 3].symbol);
    auto d = [](const ex& e, const ex& x) { return derivative(e, ex_to<symbol>(x)); };
    const ex g0 = named(m, "g0");
    const ex th1 = q[0], th2 = q[0] + q[1], th3 = q[0] + q[1] + q[2];
    const ex V = g0 * (named(m, "m1") * named(m, "lc1") * sin(th1) +
                       named(m, "m2") * (named(m, "l1") * sin(th1) + named(m, "lc2") * sin(th2)) +
                       named(m, "m3") * (named(m, "l1") * sin(th1) + named(m, "l2") * sin(th2) + named(m, "lc3") * sin(th3)));
    std::mt19937 random(3);
    for (int i = 0; i < 3; ++i) {
        ex c = 0;
        for (unsigned j = 0; j < 3; ++j)
            for (unsigned k = 0; k < 3; ++k)
                c += (d(M(i, j), q[k]) + d(M(i, k), q[j]) - d(M(j, k), q[i])) / 2 * w[j] * w[k];
        const ex spec_c = named(m, "k" + std::to_string(i + 1));
        const ex spec_G = named(m, "G" + std::to_string(i + 1));
        EXPECT_TRUE(vanishes(c - spec_c)) << "k" << i + 1;
        EXPECT_TRUE(vanishes(d(V, q[i]) - spec_G)) << "G" << i + 1;
        for (int t = 0; t < 10; ++t) {
            const ArmPoint p = random_point(m, random);
            EXPECT_TRUE(close(value_at(c, p.substitution), value_at(spec_c, p.substitution), 1e-12, 1e-12));
        }
    }
}

TEST(MassMatrix, RatesAreTheSolveWithM) {
    const Model& m = arm().model;
    std::mt19937 random(11);
    const planar_arm3::Params<double> pd{};
    const planar_arm3::Params<float> pf{};
    for (int t = 0; t < 200; ++t) {
        const ArmPoint p = random_point(m, random);
        const Eigen::Vector3d expected = mass_at(m, p.substitution).ldlt().solve(forces_at(m, p.substitution));
        planar_arm3::StateVector<double> x;
        planar_arm3::InputVector<double> u;
        planar_arm3::StateVector<float> xf;
        planar_arm3::InputVector<float> uf;
        for (int i = 0; i < 6; ++i) x[i] = p.x[i], xf[i] = static_cast<float>(p.x[i]);
        for (int j = 0; j < 3; ++j) u[j] = p.u[j], uf[j] = static_cast<float>(p.u[j]);
        const auto generated = planar_arm3::rate(pd, x, u, planar_arm3::DisturbanceVector<double>{});
        const auto generated_float = planar_arm3::rate(pf, xf, uf, planar_arm3::DisturbanceVector<float>{});
        const double scale = expected.cwiseAbs().maxCoeff() + 1;
        for (int i = 0; i < 3; ++i) {
            EXPECT_TRUE(close(value_at(m.rate(3 + i, 0), p.substitution), expected(i), 1e-11, scale));
            EXPECT_TRUE(close(generated[3 + i], expected(i), 1e-11, scale)) << "t " << t;
            EXPECT_TRUE(close(generated_float[3 + i], expected(i), 2e-4, scale)) << "t " << t;
        }
        // f and g split the same rate.
        for (int i = 0; i < 3; ++i) {
            double affine = value_at(m.f(3 + i, 0), p.substitution);
            for (unsigned j = 0; j < 3; ++j) affine += value_at(m.g(3 + i, j), p.substitution) * p.u[j];
            EXPECT_TRUE(close(affine, expected(i), 1e-11, scale));
        }
    }
}

TEST(MassMatrix, ComputedTorqueIsTheLinearizingLawAndMvPlusN) {
    const Compiled& c = arm();
    const Model& m = c.model;
    const Law& law = c.laws.at(0);
    ASSERT_EQ(law.modes.size(), 1u);
    EXPECT_NE(law.doc.find("computed torque"), std::string::npos);
    // The general law u = A^-1 (v - b) of the derivation, at numbers.
    matrix v(3, 1);
    for (unsigned i = 0; i < 3; ++i) v(i, 0) = realsymbol("v" + std::to_string(i + 1));
    std::mt19937 random(5);
    std::uniform_real_distribution<double> new_input(-50, 50);
    const planar_arm3::Params<double> p{};
    const planar_arm3::computed_torque::Gains<double> gains{};
    for (int t = 0; t < 100; ++t) {
        ArmPoint point = random_point(m, random);
        planar_arm3::StateVector<double> x;
        for (int i = 0; i < 6; ++i) x[i] = point.x[i];
        const auto out = planar_arm3::computed_torque::evaluate(p, gains, x);
        const double v_out[3] = {out.v_y1, out.v_y2, out.v_y3};
        Eigen::Matrix3d A;
        Eigen::Vector3d b, vv;
        for (unsigned i = 0; i < 3; ++i) {
            vv(i) = v_out[i];
            b(i) = value_at(c.derivation.decoupling.b(i, 0), point.substitution);
            for (unsigned j = 0; j < 3; ++j) A(i, j) = value_at(c.derivation.decoupling.A(i, j), point.substitution);
        }
        const Eigen::Vector3d general = A.lu().solve(vv - b);
        // M v + n, with n = -(forces at u = 0).
        lst at_zero_input;
        for (const ex& r : point.substitution)
            at_zero_input.append(r.lhs().is_equal(m.inputs[0].symbol) || r.lhs().is_equal(m.inputs[1].symbol) ||
                                         r.lhs().is_equal(m.inputs[2].symbol)
                                     ? r.lhs() == 0
                                     : r);
        const Eigen::Vector3d textbook = mass_at(m, point.substitution) * vv - forces_at(m, at_zero_input);
        const double scale = general.cwiseAbs().maxCoeff();
        for (int j = 0; j < 3; ++j) {
            EXPECT_TRUE(close(out.u[j], general(j), 1e-10, scale)) << "t " << t;
            EXPECT_TRUE(close(out.u[j], textbook(j), 1e-12, scale)) << "t " << t;
        }
        // Closed loop: each joint's acceleration is its v.
        const auto rate = planar_arm3::rate(p, x, out.u, planar_arm3::DisturbanceVector<double>{});
        for (int i = 0; i < 3; ++i) EXPECT_TRUE(close(rate[3 + i], v_out[i], 1e-9, 1 + std::abs(v_out[i])));
    }
}

TEST(MassMatrix, ComputedTorqueBringsTheArmHomeInFloat) {
    // From a folded arm at rest to q = 0 (arm straight along +x), poles -20 double:
    // the error after 1 s is e^-20 (1 + 20) of the start, far below float's resolution.
    planar_arm3::StateVector<float> x{{2.0f, -1.5f, 1.0f, 0, 0, 0}};
    const planar_arm3::Params<float> p{};
    const planar_arm3::computed_torque::Gains<float> gains{};
    const float dt = 1e-4f;
    float largest_torque = 0;
    for (int k = 0; k < 10000; ++k) {
        const auto u = planar_arm3::computed_torque::evaluate(p, gains, x).u;
        for (int j = 0; j < 3; ++j) largest_torque = std::max(largest_torque, std::abs(u[j]));
        x = ctrlgen::rk4_step([&](float, const planar_arm3::StateVector<float>& s) {
            return planar_arm3::rate(p, s, u, planar_arm3::DisturbanceVector<float>{});
        }, 0.0f, x, dt);
    }
    for (int i = 0; i < 6; ++i) EXPECT_LT(std::abs(x[i]), 1e-4f) << i;
    EXPECT_GT(largest_torque, 10.0f);  // it did work against gravity and inertia
}

namespace {

const char* const kBlock = R"spec(name = "two"
[parameters]
m = 1.5
[definitions]
M = [["m", "0.1*cos(q2)"], ["0.1*cos(q2)", "m"]]
[[state]]
name = "q1"
rate = "w1"
[[state]]
name = "q2"
rate = "w2"
[[state]]
name = "w1"
[[state]]
name = "w2"
[[mass_matrix]]
states = ["w1", "w2"]
M = "M"
forces = ["u1 - sin(q1)", "u2"]
[[input]]
name = "u1"
[[input]]
name = "u2"
)spec";

std::string error_of(const std::string& spec) {
    try {
        parse_spec(spec, "two.toml");
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
    const auto at = text.find(from);
    if (at == std::string::npos) throw std::logic_error("no " + from);
    return text.replace(at, from.size(), to);
}

}  // namespace

TEST(MassMatrix, TheReaderAcceptsAGoodBlock) {
    EXPECT_EQ(error_of(kBlock), "");
    const Model m = parse_spec(kBlock, "two.toml");
    EXPECT_EQ(m.mass_matrix_blocks.size(), 1u);
    EXPECT_FALSE(m.intermediates.empty());
}

TEST(MassMatrix, TheReaderRejectsABadBlockWithItsLine) {
    const std::string not_symmetric = replaced(kBlock, "[\"0.1*cos(q2)\", \"m\"]", "[\"0.2*cos(q2)\", \"m\"]");
    EXPECT_NE(error_of(not_symmetric).find("two.toml:5: [[mass_matrix]] at line 16: key `M`: not symmetric: M(1,2) = cos(q2)/10 but M(2,1) = cos(q2)/5"), std::string::npos)
        << error_of(not_symmetric);
    const std::string indefinite = replaced(kBlock, "0.1*cos(q2)\"], [\"0.1*cos(q2)", "2*cos(q2)\"], [\"2*cos(q2)");
    EXPECT_NE(error_of(indefinite).find("key `M`: not positive definite at"), std::string::npos) << error_of(indefinite);
    EXPECT_NE(error_of(replaced(kBlock, "states = [\"w1\", \"w2\"]", "states = [\"w1\"]")).find("1 states need a 1 x 1 matrix, not 2 x 2"),
              std::string::npos);
    EXPECT_NE(error_of(replaced(kBlock, "states = [\"w1\", \"w2\"]", "states = [\"w1\", \"w3\"]")).find("`w3` is not a [[state]]"),
              std::string::npos);
    EXPECT_NE(error_of(replaced(kBlock, "name = \"w2\"\n", "name = \"w2\"\nrate = \"0\"\n")).find("its rate is given by the [[mass_matrix]]"),
              std::string::npos);
    EXPECT_NE(error_of(replaced(kBlock, "M = \"M\"", "M = \"m\"")).find("`m` is not a matrix definition"), std::string::npos);
    EXPECT_NE(error_of(replaced(kBlock, "\"u2\"]\n[[input]]", "\"u2*u2\"]\n[[input]]")).find("not affine in the inputs"),
              std::string::npos);
    EXPECT_NE(error_of(replaced(kBlock, "forces = [\"u1 - sin(q1)\", \"u2\"]", "forces = [\"u1\"]")).find("2 states need 2 forces"),
              std::string::npos);
    EXPECT_NE(error_of(replaced(kBlock, "0.1*cos(q2)\"], [\"0.1*cos(q2)", "0.1*u1\"], [\"0.1*u1")).find("depends on the input `u1`"),
              std::string::npos);
}

namespace {

// A random mechanism of k = 2 or 3 degrees of freedom: M diagonally dominant
// (so positive definite) with angle-dependent entries, some written as
// definitions; forces with velocity products, gravity-like terms and an input
// matrix B(q) that is invertible; outputs the positions.
std::string random_block_spec(int index, std::mt19937& random) {
    auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(random); };
    auto pick = [&](int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(random); };
    const int k = pick(2, 3);
    auto angle = [&] { return fmt::format("{}(q{})", pick(0, 1) ? "cos" : "sin", pick(1, k)); };
    std::string s = fmt::format("name = \"block_{}\"\n[parameters]\np = {:.3f}\n[definitions]\n", index, uniform(0.5, 2));
    std::string rows;
    for (int i = 1; i <= k; ++i) {
        std::string row;
        for (int j = 1; j <= k; ++j) {
            const int a = std::min(i, j), b = std::max(i, j);
            const std::string name = fmt::format("m{}{}", a, b);
            if (i <= j) {
                const std::string entry = i == j ? fmt::format("{:.3f} + {:.3f}*{}", uniform(2, 4), uniform(-0.3, 0.3), angle())
                                                 : fmt::format("{:.3f}*{} + {:.3f}*p", uniform(-0.3, 0.3), angle(), uniform(-0.1, 0.1));
                s += fmt::format("{} = \"{}\"\n", name, entry);
            }
            row += fmt::format("{}\"{}\"", j > 1 ? ", " : "", name);
        }
        rows += fmt::format("{}[{}]", i > 1 ? ", " : "", row);
    }
    s += "M = [" + rows + "]\n";
    for (int i = 1; i <= k; ++i) s += fmt::format("[[state]]\nname = \"q{}\"\nrate = \"w{}\"\n", i, i);
    for (int i = 1; i <= k; ++i) s += fmt::format("[[state]]\nname = \"w{}\"\n", i);
    s += "[[mass_matrix]]\nstates = [";
    for (int i = 1; i <= k; ++i) s += fmt::format("{}\"w{}\"", i > 1 ? ", " : "", i);
    s += "]\nM = \"M\"\nforces = [";
    for (int i = 1; i <= k; ++i) {
        std::string force = fmt::format("({:.3f} + {:.3f}*{})*u{}", uniform(1, 2), uniform(-0.4, 0.4), angle(), i);
        if (i > 1) force += fmt::format(" + {:.3f}*u{}", uniform(-0.2, 0.2), i - 1);
        force += fmt::format(" - {:.3f}*w{}*w{}*{} - {:.3f}*p*{} - {:.3f}*w{}", uniform(0, 1), pick(1, k), pick(1, k), angle(),
                             uniform(0, 2), angle(), uniform(0, 0.5), i);
        s += fmt::format("{}\"{}\"", i > 1 ? ", " : "", force);
    }
    s += "]\n";
    for (int i = 1; i <= k; ++i) s += fmt::format("[[input]]\nname = \"u{}\"\n", i);
    for (int i = 1; i <= k; ++i) s += fmt::format("[[output]]\nname = \"y{}\"\nexpr = \"q{}\"\n", i, i);
    s += "[[controller]]\nname = \"ct\"\nmethod = \"io_linearization\"\npoles = [";
    for (int i = 1; i <= k; ++i) s += fmt::format("{}[-3, -4]", i > 1 ? ", " : "");
    return s + "]\n";
}

}  // namespace

// Random mechanisms through reader, derivation and computed torque: the rates
// are the solve with M, and under the law each joint's acceleration is its v.
TEST(MassMatrix, RandomMechanismsSolveAndLinearize) {
    std::mt19937 random(2026);
    std::uniform_real_distribution<double> angle(-3, 3), rate(-2, 2), torque(-3, 3);
    for (int index = 0; index < 40; ++index) {
        const std::string spec = random_block_spec(index, random);
        SCOPED_TRACE(spec);
        const Compiled c = compile_model(parse_spec(spec, "block.toml"));
        const Model& m = c.model;
        const Law& law = c.laws.at(0);
        ASSERT_NE(law.doc.find("computed torque"), std::string::npos);
        const size_t k = m.inputs.size();
        for (int t = 0; t < 5; ++t) {
            lst point = m.parameter_values();
            for (size_t i = 0; i < 2 * k; ++i) point.append(m.states[i].symbol == (i < k ? angle(random) : rate(random)));
            lst with_input = point;
            for (size_t j = 0; j < k; ++j) with_input.append(m.inputs[j].symbol == torque(random));
            Eigen::MatrixXd M(k, k);
            Eigen::VectorXd F(k);
            for (unsigned i = 0; i < k; ++i) {
                F(i) = value_at(m.mass_matrix_blocks[0].forces(i, 0), with_input);
                for (unsigned j = 0; j < k; ++j) M(i, j) = value_at(m.mass_matrix_blocks[0].M(i, j), with_input);
            }
            const Eigen::VectorXd expected = M.ldlt().solve(F);
            for (unsigned i = 0; i < k; ++i) EXPECT_TRUE(close(value_at(m.rate(k + i, 0), with_input), expected(i), 1e-11, 1));
            // The law at this state: gains at their values, the signals v by their expressions.
            lst at_law = point;
            for (const LawParameter& g : law.parameters) at_law.append(g.symbol == g.value);
            std::vector<double> v;
            for (const Signal& s : law.signals) {
                v.push_back(value_at(s.expr, at_law));
                at_law.append(s.symbol == v.back());
            }
            lst closed = point;
            for (size_t j = 0; j < k; ++j) closed.append(m.inputs[j].symbol == value_at(law.modes[0].outputs[j], at_law));
            for (unsigned i = 0; i < k; ++i) EXPECT_TRUE(close(value_at(m.rate(k + i, 0), closed), v[i], 1e-10, 1));
        }
    }
}
