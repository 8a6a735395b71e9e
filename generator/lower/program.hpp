// The lowered program: what a generated file computes, in no language.
//
// Between the Law (synthesis/law.hpp) and the text sits this small typed
// module: records with documented fields (Params, Gains, Output, Control,
// Memory, Reference, Coefficients), enumerations, constants, and functions
// with typed arguments whose bodies are statements (declare, assign, if,
// return, calls of the runtime's kernels, comments) over one pool of
// expressions. Every decision about what the code does (which functions
// exist, which temporaries are shared, which divisions are paired, where the
// fault test goes, saturation and anti-windup, how controller states step) is
// made while lowering (generator/lower/); a printer (generator/print/) only
// spells it: C++ templated on the scalar, or C99 once per scalar type.
//
// The expressions are a concrete syntax: a Product's factors are multiplied
// left to right, a Sum's terms added left to right, and a Group is a pair of
// parentheses the evaluation order needs (or that the C++ printer always
// printed there). Printers add no parentheses and remove none, so the order
// of every floating-point operation is the program's, the same in every
// backend: a C law and a C++ law built from one program round alike.
#pragma once

#include <ginac/ginac.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace ctrlgen::lower {

// ---------------------------------------------------------------- types

// The type of an argument, a field, a local or a result. `scalar` is the
// generated code's floating-point type (the C++ template parameter Scalar;
// float or double in C, one instantiation each).
struct Type {
    enum class Kind : std::uint8_t {
        none,     // a function that returns nothing
        scalar,
        boolean,
        integer,  // a constant's type (kStates)
        mode,     // the law's Mode enumeration
        vector,   // `size` scalars (size_name: the constant that names the size, e.g. kStates)
        matrix,   // rows x cols scalars, row-major
        record,   // a record of this module (`name`) or of the model's (Params)
    };
    Kind kind = Kind::scalar;
    std::string name;  // record: the record's name
    int rows = 0, cols = 0;
    std::string rows_name, cols_name;  // named sizes (kStates), empty for a literal size
    bool scalar_free = false;          // record: one without scalar fields (a Memory holding a mode only)
    // Another module of the model that declares it (Module::uses): a record
    // of that module (the observer "ekf"'s Memory), a vector whose named size
    // is that module's constant (ekf's kMeasurements). Empty: this module's,
    // or the model's.
    std::string module;

    static Type none() { return {Kind::none, {}, 0, 0, {}, {}, false, {}}; }
    static Type scalar() { return {}; }
    static Type boolean() { return {Kind::boolean, {}, 0, 0, {}, {}, false, {}}; }
    static Type integer() { return {Kind::integer, {}, 0, 0, {}, {}, false, {}}; }
    static Type mode() { return {Kind::mode, {}, 0, 0, {}, {}, false, {}}; }
    static Type vector(int size, std::string size_name = {}) {
        return {Kind::vector, {}, size, 1, std::move(size_name), {}, false, {}};
    }
    static Type matrix(int rows, int cols, std::string rows_name = {}, std::string cols_name = {}) {
        return {Kind::matrix, {}, rows, cols, std::move(rows_name), std::move(cols_name), false, {}};
    }
    static Type record(std::string name, bool scalar_free = false) {
        return {Kind::record, std::move(name), 0, 0, {}, {}, scalar_free, {}};
    }
    // This type, declared by the module `of` (a record, a named size).
    Type of_module(std::string of) const {
        Type t = *this;
        t.module = std::move(of);
        return t;
    }
};

// ---------------------------------------------------------------- expressions

using ExprId = int;

// A place a value is read from or written to: `root` (an argument, a local,
// a module constant), then optionally a field, then optionally one or two
// indices: p.m, x[0], r.y1[2], out.u[1], out(0, 2), k.k3, t4.
struct Place {
    Place() = default;
    Place(std::string root_, std::string field_ = {}, std::vector<int> index_ = {})
        : root(std::move(root_)), field(std::move(field_)), index(std::move(index_)) {}
    std::string root;
    std::string field;
    std::vector<int> index;  // none, one (vector) or two (matrix: row, column)
    std::string index_scope;  // an index given by name: output (y[output::x1]); the name is index_name
    std::string index_name;

    bool operator==(const Place& o) const { return root == o.root && field == o.field && index == o.index; }
};

// The place a C-like spelling names: "t4", "p.m", "x[0]", "r.y1[2]",
// "out(0, 2)" (what the emitter's access maps wrote).
Place place_of(const std::string& text);

struct Expr {
    enum class Kind : std::uint8_t {
        number,     // `value`: an exact rational or a double the printer spells as a literal of the scalar type
        constant,   // a named constant of the language-neutral runtime: `name` (pi)
        read,       // `place`
        sum,        // args added left to right; `negated[i]`: subtract args[i] (never the first)
        product,    // `negative`: a leading minus; args (the numerator) multiplied left to right, then divided
                    // by the product of `denominator` (in one Group when `grouped`); no args: the number 1
        group,      // args[0] in parentheses
        call,       // `name` (symbolic/functions.hpp: sin, sqrt, sign, ...; or a runtime kernel) of args
        relation,   // args[0] `name` args[1], name one of < <= > >= == !=
        logical,    // args joined by `name` (&& or ||), each as it is (Group them where needed)
        negation,   // !args[0]
        mode_value, // the Mode enumerator `name` (of `module`'s Mode when it is given)
        mode_index, // the mode in `place` as a scalar (the previous mode in a guard)
        invoke,     // a function of this module, `name`, of args (whole arguments: reads of a root);
                    // of another module of the model when `module` names it (ekf's update)
        list,       // the numbers args as an initializer, row-major (a matrix of numbers)
    };
    Kind kind = Kind::number;
    GiNaC::numeric value;
    std::string name;
    Place place;
    std::vector<ExprId> args;
    std::vector<bool> negated;           // sum
    bool negative = false;               // product
    std::vector<ExprId> denominator;     // product
    bool grouped = false;                // product: the denominator in parentheses
    std::string module;                  // invoke, mode_value: the other module that declares it (Module::uses)
};

// The expressions of a module: one pool, nodes referred to by index. A node
// can be read from several statements (a Place, a number), and the same
// subexpression is one node when the lowering shares it.
class ExprPool {
public:
    ExprId add(Expr e) {
        nodes_.push_back(std::move(e));
        return static_cast<ExprId>(nodes_.size() - 1);
    }
    const Expr& operator[](ExprId id) const { return nodes_[static_cast<size_t>(id)]; }
    size_t size() const { return nodes_.size(); }

    ExprId number(const GiNaC::numeric& v);
    ExprId truth(bool value);  // the constant true or false
    ExprId read(Place p);
    ExprId group(ExprId e);
    ExprId call(std::string name, std::vector<ExprId> args);
    ExprId relation(std::string op, ExprId lhs, ExprId rhs);
    ExprId logical(std::string op, std::vector<ExprId> args);
    ExprId negation(ExprId e);
    ExprId mode_value(std::string name, std::string module = {});
    ExprId invoke(std::string function, std::vector<ExprId> args, std::string module = {});
    ExprId root(const std::string& name) { return read(Place{name, {}, {}}); }
    // A product: a factor that is itself a product without sign and
    // denominator (x*x, a power) joins the list, so that the program's order
    // is the printed order: a*x*x multiplies (a*x)*x, as C does.
    ExprId product(bool negative, std::vector<ExprId> numerator, std::vector<ExprId> denominator = {},
                   bool grouped = false);
    ExprId sum(std::vector<ExprId> terms, std::vector<bool> negated);
    // Whether the printed expression contains a multiplication sign: a
    // single denominator factor that does is put in parentheses.
    bool multiplies(ExprId id) const;

private:
    std::vector<Expr> nodes_;
};

// ---------------------------------------------------------------- statements

struct Statement;
using Block = std::vector<Statement>;

struct Statement {
    enum class Kind : std::uint8_t {
        declare,  // const `type` `name` = value (a local, never assigned again unless `mutable_local`)
        assign,   // place = value
        if_,      // if (value) then_block else else_block
        ret,      // return value (or the named result `name`; or nothing)
        call,     // the kernel `name` of args, its result unused (fault(out), zero_order_hold(...));
                  // `own`: a function of this module (prepare(memory, dt))
        comment,  // `text`, a comment line of its own (or after the statement, see trailing)
    };
    // How a printer breaks a long statement: where it likes (flow), only
    // between the terms of a sum (a sum of products never broken inside
    // one), or one operand of a logical per line.
    enum class Layout : std::uint8_t { flow, between_terms, operand_per_line };
    Kind kind = Kind::comment;
    Type type;                 // declare
    std::string name;          // declare: the local; ret: a named result; call: the kernel
    bool mutable_local = false;
    bool own = false;          // call: of this module's function
    bool wrap = false;         // comment: broken into lines of the printer's width (else one line as it is)
    Layout layout = Layout::flow;
    Place place;               // assign
    std::optional<ExprId> value;
    std::vector<ExprId> args;  // call
    Block then_block, else_block;
    std::string text;          // comment; for an if_, a comment after its opening line
    std::string trailing;      // a comment after the statement on its line

    static Statement declare(Type t, std::string name, ExprId value);
    static Statement assign(Place target, ExprId value);
    static Statement if_then(ExprId condition, Block then_block, std::string text = {});
    static Statement ret(std::optional<ExprId> value = std::nullopt);
    static Statement ret_named(std::string name);
    static Statement call(std::string kernel, std::vector<ExprId> args);
    static Statement comment(std::string text);
};

// ---------------------------------------------------------------- declarations

struct Field {
    std::string name;
    Type type;
    std::optional<ExprId> initial;  // the default (a number, a Mode)
    std::string doc;                // what it holds, with its unit
    bool zeroed = false;            // without an initial value: zero (else left to the caller)
    std::vector<std::string> comment_above;  // comment lines before it (a group of fields)
};

struct Record {
    std::string name;  // Params, Gains, Output, Control, Memory, Reference, Coefficients
    std::vector<Field> fields;
    std::vector<std::string> doc;  // comment lines above it
    bool scalar_dependent = true;  // false: no scalar field (a Memory holding a mode only)
};

struct Enumeration {
    std::string name;  // empty: unnamed indices (state::x1 = 0, ...)
    std::string scope; // the names' scope (state, input, measurement); empty for the Mode
    std::vector<std::string> values;
    std::vector<std::string> docs;  // per value its doc and [unit], or none
    std::vector<std::string> doc;   // comment lines above it
};

struct Constant {
    std::string scope;  // empty, or a group (design_time)
    std::string name;
    Type type;      // integer, boolean or scalar (a double in every backend)
    std::string value;  // the literal as the spec's number prints (shortest round trip)
    std::string doc;
};

struct Argument {
    std::string name;
    Type type;
    bool output = false;  // written by the function (Memory&), else read only (const)
    bool used = true;     // false: the function does not read it (printers silence the warning)
};

// A function. `variant` says which of a law's forms it is: "" (parameters
// and gains), "coefficients" (reads the parameter-only coefficients from k);
// printers of a language without overloading put it in the name.
struct Function {
    std::string name;
    std::string variant;
    Type result;
    std::vector<Argument> arguments;
    std::string result_name;  // the named result every return returns (out), declared first, zeroed
    Block body;
    std::string doc;
    std::vector<std::string> notes;  // comment lines above it, as they are
    int operations = 0;       // arithmetic operations and calls, every branch counted
    // Which convenience it is: a call forwarding to another with default
    // arguments (a zero reference, an unused Memory). Printers of languages
    // without overloading may leave it out.
    bool forwarding = false;
    bool compile_time = false;  // evaluable at compile time (constexpr)
    // Parameter-only subexpressions a float cannot hold at the spec's values:
    // an instantiation in float must not compile ("canonical form = value").
    std::vector<std::string> outside_float;
};

// The lowering's decisions that save operations, each of which can be
// turned off to measure what it saves (tools/pass_cost.sh): the generated
// code is the same law either way (tests/test_lowering.cpp), only dearer.
struct LoweringOptions {
    bool cost_driven_rewrites = true;  // printed_form(): factors out of sums, Horner form (lower/printed_form)
    bool parameter_grouping = true;    // a product's parameter-only factors in one factor, a sum's terms first
    bool shared_temporaries = true;    // a node used twice is computed once, into a temporary
    bool shared_reciprocals = true;    // 1/x, 1/x^2, 1/x^3 of one base: one division
    bool paired_reciprocals = true;    // 1/a and 1/b from one division, 1/(a b)
    bool grouped_inputs = true;        // control(): inputs that share no signal one group after the other
    bool shared_selection = true;      // what the mode selection computes, a mode's body reads (lower/shared_values.cpp)
    // A parameter-only denominator (1/p.N) as a factor of its own, computed
    // once (a temporary, or k.kN with the coefficients ahead) and multiplied
    // by, not divided by at each use: an observer's (its rate divides by
    // parameters several times a sample). Off for laws, whose plain and
    // folded calls divide as the spec writes it.
    bool parameter_reciprocals = false;
    // Which of evaluate, control, step and controller_rates have a body of
    // their own in both variants (without k, reading p and c; with k, reading
    // the coefficients): `both` (each body twice); `plain_forwards` (the call
    // without k computes k = coefficients(p, c) and calls the one with k);
    // `k_forwards` (the call with k calls the one without, p and c); or
    // `by_rule`, as lower_law() decides per law (one_body_rule(): k_forwards
    // for a law without coefficients, else both: docs/performance.md, "One
    // body per variant").
    enum class Bodies : std::uint8_t { by_rule, both, plain_forwards, k_forwards };
    Bodies bodies = Bodies::by_rule;
};

// The option named `name` (cost_driven_rewrites, ...), or nullptr.
bool* lowering_option(LoweringOptions& options, const std::string& name);

// What a law's module is like, for the printers' choice of calling
// conventions (a Memory to pass, a Reference, output or state feedback).
struct LawShape {
    bool has_states = false;      // controller states in a Memory<Scalar>, advanced by step()
    bool remembers_mode = false;  // a Memory (without scalars when there are no states) holding the mode
    bool tracks = false;          // a Reference argument r
    bool reads_outputs = false;   // measures y (a MeasurementVector), not the state x
    int inputs = 0;               // the plant's inputs the law computes
    int measurements = 0;
    int states = 0;
};

// One generated file's worth: a model's or a law's.
struct Module {
    LawShape shape;     // a law's
    std::string model;  // the model's name (the outer namespace or prefix)
    std::string law;    // the law's name, empty for the model's module
    std::string spec_identity;        // "NAME.toml (sha256 ...)": which spec, which bytes
    std::vector<std::string> banner;  // comment paragraphs at the top, after the spec's identity
    // The other modules of the model it refers to by Type::module and
    // Expr::module (a law's observer, "ekf"): each printer includes their file.
    std::vector<std::string> uses;
    std::vector<Constant> constants;
    std::vector<Enumeration> enumerations;
    std::vector<Record> records;
    std::vector<Function> functions;
    ExprPool expressions;
};

// Arithmetic operations by kind in an expression as the printers print it
// (every node counted at each use: shared ones are Places).
struct OperationCounts {
    int additions = 0, multiplications = 0, divisions = 0, calls = 0, comparisons = 0;
    int total() const { return additions + multiplications + divisions + calls + comparisons; }
    OperationCounts& operator+=(const OperationCounts& o);
};
OperationCounts count_operations(const ExprPool& pool, ExprId e);
OperationCounts count_operations(const ExprPool& pool, const Block& block);

}  // namespace ctrlgen::lower
