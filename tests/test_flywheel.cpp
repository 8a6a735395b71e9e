// The flywheel rotor of Sivrioglu (2007), specs/amb_flywheel.toml: the spec
// states the centre-of-mass equations (26) with the forces (27); the generator
// transforms them to the bearing axes (28), (31), (33). Here the derived
// bearing accelerations are compared, as expressions, with the paper's
// decoupled (29)-(34) under the paper's own assumption (the other bearing's
// forces and the spin taken as zero), corrected where docs/paper-errata.md
// says so; then what that assumption drops is derived and sized with Table 1.
#include "support.hpp"

using namespace GiNaC;
using namespace ctrlgen;
using ctrlgen::test::close;
using ctrlgen::test::compiled;
using ctrlgen::test::same_expression;

namespace {

ex symbol_of(const Model& m, const std::string& name) {
    const Variable* v = m.find(name);
    if (!v) throw std::runtime_error("no symbol " + name);
    return v->symbol;
}

struct Flywheel {
    const Compiled& c = compiled("amb_flywheel.toml");
    const Model& m = c.model;
    ex x_u = symbol_of(m, "x_u"), x_l = symbol_of(m, "x_l"), y_u = symbol_of(m, "y_u"), y_l = symbol_of(m, "y_l");
    ex v_xu = symbol_of(m, "v_xu"), v_xl = symbol_of(m, "v_xl"), v_yu = symbol_of(m, "v_yu"), v_yl = symbol_of(m, "v_yl");
    ex u1 = symbol_of(m, "u1"), u2 = symbol_of(m, "u2"), u3 = symbol_of(m, "u3"), u4 = symbol_of(m, "u4");
    ex u5 = symbol_of(m, "u5"), u6 = symbol_of(m, "u6"), u7 = symbol_of(m, "u7"), u8 = symbol_of(m, "u8");
    ex a_x = symbol_of(m, "a_x"), a_y = symbol_of(m, "a_y");
    ex M = symbol_of(m, "M"), I_r = symbol_of(m, "I_r"), I_a = symbol_of(m, "I_a");
    ex l_u = symbol_of(m, "l_u"), l_l = symbol_of(m, "l_l"), K = symbol_of(m, "K");
    ex X0 = symbol_of(m, "X0"), Y0 = symbol_of(m, "Y0"), omega = symbol_of(m, "omega");

    // The derived accelerations at the bearings (the rates of the velocity states).
    ex ddx_u() const { return m.rate(4, 0); }
    ex ddx_l() const { return m.rate(5, 0); }
    ex ddy_u() const { return m.rate(6, 0); }
    ex ddy_l() const { return m.rate(7, 0); }

    // The paper's a_u (30) with I_r where it prints I_u, and a_l (32).
    ex a_u() const { return 1 / M + pow(l_u, 2) / I_r; }
    ex a_l() const { return 1 / M + pow(l_l, 2) / I_r; }

    // The coil forces (27), each across its own gap; the paper's K_u, K_l are Table 1's one K.
    ex f1() const { return K * u1 / pow(X0 - x_u, 2); }
    ex f3() const { return K * u3 / pow(X0 + x_u, 2); }
    ex f2() const { return K * u2 / pow(Y0 - y_u, 2); }
    ex f4() const { return K * u4 / pow(Y0 + y_u, 2); }
    ex f5() const { return K * u5 / pow(X0 - x_l, 2); }
    ex f7() const { return K * u7 / pow(X0 + x_l, 2); }
    ex f6() const { return K * u6 / pow(Y0 - y_l, 2); }
    ex f8() const { return K * u8 / pow(Y0 + y_l, 2); }

    // The paper's assumption for one bearing: the other bearing's coils off, no spin, and
    // (29)-(34) have no base acceleration either.
    exmap upper_only() const { return {{u5, 0}, {u6, 0}, {u7, 0}, {u8, 0}, {omega, 0}, {a_x, 0}, {a_y, 0}}; }
    exmap lower_only() const { return {{u1, 0}, {u2, 0}, {u3, 0}, {u4, 0}, {omega, 0}, {a_x, 0}, {a_y, 0}}; }

    // How much of the coil force with input `coil` (its gap `gap`) reaches the acceleration `rate`.
    ex force_coefficient(const ex& rate, const ex& coil, const ex& gap) const {
        return rate.diff(ex_to<symbol>(coil)) * pow(gap, 2) / K;
    }

    double at_table1(const ex& e) const {
        const ex value = evalf(e.subs(m.parameter_values()));
        if (!is_a<numeric>(value)) throw std::runtime_error("not a number at Table 1: " + to_text(value));
        return ex_to<numeric>(value).to_double();
    }
};

}  // namespace

TEST(Flywheel, UpperXMatchesEq29And30UnderThePapersAssumption) {
    Flywheel s;
    const ex derived = s.ddx_u().subs(s.upper_only());
    // (29), first line, with the fraction the conversion broke ("1/(I_r f_3 l_u)") read as f_3 l_u / I_r.
    const ex line1 = s.f1() / s.M - s.f3() / s.M + s.l_u * (s.f1() * s.l_u / s.I_r - s.f3() * s.l_u / s.I_r);
    // (29), second line, with K_u = K.
    const ex line2 = s.a_u() * (s.K * s.u1 / pow(s.X0 - s.x_u, 2) - s.K * s.u3 / pow(s.X0 + s.x_u, 2));
    EXPECT_TRUE(same_expression(derived, line1));
    EXPECT_TRUE(same_expression(derived, line2));
}

TEST(Flywheel, LowerXMatchesEq31And32UnderThePapersAssumption) {
    Flywheel s;
    const ex derived = s.ddx_l().subs(s.lower_only());
    const ex line1 = s.f5() / s.M - s.f7() / s.M - s.l_l * (-s.f5() * s.l_l / s.I_r + s.f7() * s.l_l / s.I_r);
    const ex line2 = s.a_l() * (s.K * s.u5 / pow(s.X0 - s.x_l, 2) - s.K * s.u7 / pow(s.X0 + s.x_l, 2));
    EXPECT_TRUE(same_expression(derived, line1));
    EXPECT_TRUE(same_expression(derived, line2));
}

TEST(Flywheel, YMatchesEq34UnderThePapersAssumption) {
    // With (33)'s y_u = y_g - l_u theta_x and (26)'s -l_u f_yu in the theta_x equation the
    // two minus signs cancel: y gets the same a_u, a_l as x.
    Flywheel s;
    EXPECT_TRUE(same_expression(s.ddy_u().subs(s.upper_only()),
                                s.a_u() * (s.K * s.u2 / pow(s.Y0 - s.y_u, 2) - s.K * s.u4 / pow(s.Y0 + s.y_u, 2))));
    EXPECT_TRUE(same_expression(s.ddy_l().subs(s.lower_only()),
                                s.a_l() * (s.K * s.u6 / pow(s.Y0 - s.y_l, 2) - s.K * s.u8 / pow(s.Y0 + s.y_l, 2))));
}

TEST(Flywheel, BaseAccelerationEntersEveryBearingAxisAsMinusA) {
    Flywheel s;
    const symbol& ax = ex_to<symbol>(s.a_x);
    const symbol& ay = ex_to<symbol>(s.a_y);
    EXPECT_TRUE(same_expression(s.ddx_u().diff(ax), -1));
    EXPECT_TRUE(same_expression(s.ddx_l().diff(ax), -1));
    EXPECT_TRUE(same_expression(s.ddy_u().diff(ay), -1));
    EXPECT_TRUE(same_expression(s.ddy_l().diff(ay), -1));
    EXPECT_TRUE(same_expression(s.ddx_u().diff(ay), 0));
    EXPECT_TRUE(same_expression(s.ddy_l().diff(ax), 0));
}

// The whole transformation against physics rather than the paper: along the
// derived rates, the kinetic energy of (26) changes by the power of the
// bearing forces at the bearing velocities, minus that of the inertial force
// M a of the shaken base at the centre of mass; the gyroscopic terms do no
// work. A sign of (33) inconsistent with (26) would break this.
TEST(Flywheel, KineticEnergyChangesByTheBearingForcesPower) {
    Flywheel s;
    const ex L = s.l_u + s.l_l;
    const ex dx_g = (s.l_l * s.v_xu + s.l_u * s.v_xl) / L, dtheta_y = (s.v_xu - s.v_xl) / L;  // inverse of (28), (31)
    const ex dy_g = (s.l_l * s.v_yu + s.l_u * s.v_yl) / L, dtheta_x = (s.v_yl - s.v_yu) / L;  // inverse of (33)
    const ex T = s.M * (pow(dx_g, 2) + pow(dy_g, 2)) / 2 + s.I_r * (pow(dtheta_x, 2) + pow(dtheta_y, 2)) / 2;
    const ex velocities[4] = {s.v_xu, s.v_xl, s.v_yu, s.v_yl};
    const ex accelerations[4] = {s.ddx_u(), s.ddx_l(), s.ddy_u(), s.ddy_l()};
    ex dT = 0;
    for (int i = 0; i < 4; ++i) dT += T.diff(ex_to<symbol>(velocities[i])) * accelerations[i];
    const ex power = (s.f1() - s.f3()) * s.v_xu + (s.f5() - s.f7()) * s.v_xl + (s.f2() - s.f4()) * s.v_yu +
                     (s.f6() - s.f8()) * s.v_yl - s.M * (s.a_x * dx_g + s.a_y * dy_g);
    EXPECT_TRUE(same_expression(dT, power));
}

// What the paper drops: the other bearing's force. The inverse mass matrix in
// bearing coordinates is [[a_u, c], [c, a_l]] with c = 1/M - l_u l_l / I_r.
TEST(Flywheel, CouplingBetweenTheBearingsIsDerivedAndSizedWithTable1) {
    Flywheel s;
    const ex coupling = 1 / s.M - s.l_u * s.l_l / s.I_r;
    // Of each lower-bearing coil in the upper-bearing accelerations, and back (the same c).
    EXPECT_TRUE(same_expression(s.force_coefficient(s.ddx_u(), s.u5, s.X0 - s.x_l), coupling));
    EXPECT_TRUE(same_expression(s.force_coefficient(s.ddx_u(), s.u7, s.X0 + s.x_l), -coupling));
    EXPECT_TRUE(same_expression(s.force_coefficient(s.ddx_l(), s.u1, s.X0 - s.x_u), coupling));
    EXPECT_TRUE(same_expression(s.force_coefficient(s.ddy_u(), s.u6, s.Y0 - s.y_l), coupling));
    EXPECT_TRUE(same_expression(s.force_coefficient(s.ddy_l(), s.u2, s.Y0 - s.y_u), coupling));
    // The bearing's own coefficient is the paper's a_u, a_l.
    const ex a_u = s.force_coefficient(s.ddx_u(), s.u1, s.X0 - s.x_u);
    const ex a_l = s.force_coefficient(s.ddx_l(), s.u5, s.X0 - s.x_l);
    EXPECT_TRUE(same_expression(a_u, s.a_u()));
    EXPECT_TRUE(same_expression(a_l, s.a_l()));

    // Table 1: I_r < M l_u l_l, so c < 0: a force at one bearing moves the other
    // bearing's axis the opposite way (the rotor tilts more than it translates).
    const double c = s.at_table1(coupling), au = s.at_table1(a_u), al = s.at_table1(a_l);
    EXPECT_TRUE(close(au, 0.42799, 1e-4)) << "a_u [1/kg]";
    EXPECT_TRUE(close(al, 0.20557, 1e-4)) << "a_l [1/kg]";
    EXPECT_TRUE(close(c, -0.10170, 1e-4)) << "c [1/kg]";
    // In x_u'' the lower bearing's force weighs 24 % of the upper one's; in x_l''
    // the upper bearing's weighs half of the lower one's.
    EXPECT_TRUE(close(c / au, -0.2376, 1e-3)) << "c / a_u";
    EXPECT_TRUE(close(c / al, -0.4947, 1e-3)) << "c / a_l";
}

TEST(Flywheel, GyroscopicTermsComeWithTheSpinAndVanishWithoutIt) {
    Flywheel s;
    const symbol& w = ex_to<symbol>(s.omega);
    const ex L = s.l_u + s.l_l;
    const ex dtheta_x = (s.v_yl - s.v_yu) / L, dtheta_y = (s.v_xu - s.v_xl) / L;
    // (26): I_r theta_y'' gets -I_a omega theta_x', I_r theta_x'' gets +I_a omega theta_y';
    // (28), (31), (33) carry them to the bearings with the lever arms.
    EXPECT_TRUE(same_expression(s.ddx_u().diff(w), s.l_u * (-s.I_a * dtheta_x) / s.I_r));
    EXPECT_TRUE(same_expression(s.ddx_l().diff(w), -s.l_l * (-s.I_a * dtheta_x) / s.I_r));
    EXPECT_TRUE(same_expression(s.ddy_u().diff(w), -s.l_u * (s.I_a * dtheta_y) / s.I_r));
    EXPECT_TRUE(same_expression(s.ddy_l().diff(w), s.l_l * (s.I_a * dtheta_y) / s.I_r));
    // They are the whole drift of the velocities: at omega = 0 nothing but the coils moves the rotor.
    for (unsigned i = 4; i < 8; ++i) {
        EXPECT_FALSE(vanishes(s.m.f(i, 0))) << "row " << i << " has no gyroscopic term";
        EXPECT_TRUE(same_expression(s.m.f(i, 0).subs(w == 0), 0)) << "row " << i;
    }
    // Their rate in the tilt equation, I_a omega / I_r, at the 60 Hz of section 4.
    const ex tilt_coupling = -(s.ddx_u() - s.ddx_l()).diff(ex_to<symbol>(s.v_yl));  // L theta_y'' per L theta_x'
    EXPECT_TRUE(same_expression(tilt_coupling, s.I_a * s.omega / s.I_r));
    EXPECT_TRUE(close(s.at_table1(tilt_coupling.subs(w == 2 * Pi * 60)), 69.08, 1e-3)) << "rad/s";
}
